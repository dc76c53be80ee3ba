# Parameters of the whole stack (compass-stack --params config/stack.yaml, launch/compass.launch.py,
# compass-grasp-frame --params). Only what differs from each node's defaults (config/<node>.yaml) is here.
perception_node:
  ros__parameters:
    segmenter: "geometric"
    depth_source: "sensor"
    geometric:
      # Flat tools stand a few mm above the table: at 6 mm, 31 of 200 rendered scenes lost a lying fork,
      # at 4 mm 3 do (benchmarks/bench_segmentation.py). 4 mm is 4x the recordings' 1 mm depth noise:
      # with a noisier depth camera, raise it to about 4x its noise at the working distance.
      plane_distance: 0.004
compassnet_node:
  ros__parameters:
    # The default checkpoint (one noisy camera view, real and procedural shapes, people's phrasings;
    # its README.md and docs/compassnet.md say how it was trained, BENCHMARKS.md how it does).
    checkpoint: "compassnet"
grasp_node:
  ros__parameters:
    output_frame: ""  # poses in the camera frame
    # A fork or scissors lying on the table stands 3-6 mm tall: with the finger tips kept 2 mm above the
    # table and contacts 3 mm above the tips, nothing that low has a grasp. 1 mm each lets the pads close
    # on its sides (compass-sim-grasp, docs/simulation.md).
    plane_clearance: 0.001
    complete_to_plane: true  # a camera sees one side: extend each object down to the table before sampling
    antipodal:
      min_depth: 0.001
      normal_orientation: "camera"  # orient normals towards the camera (the cloud's frame origin)
      camera_position: [0.0, 0.0, 0.0]
      # Prefer grasps near the object's centroid: a tool held at one end of its handle turns in the fingers
      # as it lifts. The other three weights keep their ratio. Chosen on validation scenes, never the
      # stored seeds (docs/simulation.md).
      weight_antipodal: 0.325
      weight_support: 0.195
      weight_clearance: 0.13
      weight_centre: 0.35
