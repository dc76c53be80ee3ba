# Defaults of compassnet_node (compass_perception.ros.compassnet_node.DEFAULTS; a test keeps the two equal).
# Edit a copy and pass it with --ros-args --params-file <file>.
compassnet_node:
  ros__parameters:
    checkpoint: ""  # CompassNet checkpoint directory (compass-train output); empty = the shipped checkpoint
    text_encoder_path: ""  # text encoder dir of a checkpoint trained with one outside the packages (text.kind hf); empty = its config's
    device: "cpu"  # torch device (cpu, cuda, cuda:0)
    torch_threads: 1  # CPU threads of torch inference; 1 unless CompassNet has cores to itself
    abstain_threshold: -1.0  # abstain when the max affordance is below this; -1 = the checkpoint's
    gravity_alignment: "scene_plane"  # scene_plane (fallback up_vector) | fixed | none
    up_vector: [0.0, -1.0, 0.0]  # up in the camera frame when fixed or when no plane is visible
    min_object_points: 10  # objects with fewer finite points are ignored
    max_intent_chars: 300  # longer intents are refused (the previous one stays in force)
    status_period: 5.0  # seconds between status lines
