# Defaults of grasp_node (compass_grasp.ros.grasp_node); the same values are the code defaults
# (GraspConfig and NODE_DEFAULTS), and test/unit/grasp/test_grasp_node_params.py keeps the two equal.
# Edit a copy and pass it with --ros-args --params-file <file>.
grasp_node:
  ros__parameters:
    output_frame: ""  # frame of the published poses; empty = the cloud's frame
    output_from_input: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0]  # static transform of the cloud's frame in output_frame: x y z qx qy qz qw
    use_tf: false  # look the output transform up with tf2 (full ROS installs only)
    use_scene: true  # use AffordanceCloud.scene (objects + table) for collision checks
    top_k_markers: 5  # grippers drawn in the MarkerArray (best first)
    service_timeout_s: 2.0  # default wait (s) of /compass/get_grasp for a result of the asked intent
    service_max_timeout_s: 60.0  # longest wait (s) a GetGrasp request may ask; larger (inf, 1e12) are capped
    max_pending_requests: 16  # GetGrasp requests waiting at once; more are answered ERROR (busy)
    max_intent_chars: 300  # longest intent (characters) a GetGrasp request may carry
    service_sets_intent: true  # a GetGrasp request for another intent than the current one publishes it on /intent
    status_period: 5.0  # seconds between status lines (cloud, result and drop counts)
    backend: "antipodal"  # grasp candidate generator
    min_affordance: 0.05  # target's max affordance below this -> NO_TARGET (abstention)
    min_grasp_affordance: 0.0  # grasps with affordance at the grasp not above this are dropped
    confidence_exponent: 1.0  # grasps rank by confidence ** this x affordance (1: the paper's rule)
    nms_translation: 0.01  # NMS: grasps closer than this (m) and nms_rotation_deg are duplicates
    nms_rotation_deg: 20.0  # NMS: rotation threshold (deg)
    max_grasps: 50  # at most this many candidates published
    min_target_points: 10  # targets with fewer points -> NO_GRASP
    support_plane: [0.0, 0.0, 0.0, 0.0]  # known table plane a b c d (normal to the free side); zeros = estimate or none
    estimate_support_plane: true  # fit the table plane (RANSAC) to scene points outside the objects
    plane_distance_threshold: 0.005  # RANSAC inlier distance (m)
    plane_min_inlier_fraction: 0.3  # share of leftover scene points the plane must explain
    plane_clearance: 0.002  # gripper corners stay this far above the table (m)
    min_approach_elevation_deg: 0.0  # approaches descend at least this angle towards the table
    scene_merge_radius: 0.004  # scene points this close to an object belong to it (m)
    complete_to_plane: false  # single camera views: extrude the target's footprint to the table first
    completion_spacing: 0.004  # cell size / wall point spacing of that completion (m)
    completion_pair_depth: 0.015  # walls deeper than this under the seen top pair only with seen points (m)
    gripper:
      max_width: 0.08  # largest opening (m); Franka Hand 0.08
      min_width: 0.002  # smallest contact distance (m)
      width_margin: 0.01  # opening beyond the contact distance (m)
      finger_length: 0.05  # finger length along the approach (m)
      finger_width: 0.02  # finger extent along gripper z (m) = grasp height
      finger_thickness: 0.01  # finger extent along the closing axis (m)
      palm_depth: 0.06  # palm extent along the approach (m)
      palm_width: 0.2  # palm extent along the closing axis (m)
      palm_height: 0.06  # palm extent along gripper z (m)
    antipodal:
      num_candidates: 500  # grasp poses sampled and checked per cloud
      approaches_per_pair: 8  # approach directions per contact pair
      depths: [0.01, 0.02]  # finger depths tried per approach (m)
      min_depth: 0.003  # smallest depth when the table limits it (m)
      friction_coef: 0.5  # friction coefficient (cone half-angle atan(mu))
      anchor_oversampling: 8.0  # anchors drawn per needed pair
      affordance_bias: 0.8  # share of anchors drawn by affordance
      seed: 0  # random seed (same cloud + seed = same grasps)
      normal_radius: 0.02  # normal estimation radius (m)
      normal_max_nn: 20  # normal estimation neighbours
      normal_orientation: "centroid"  # normal orientation
      orient_k: 24  # neighbours of the local orientation test
      orient_tau: 0.0003  # local orientation offset threshold (m)
      camera_position: [0.0, 0.0, 0.0]  # camera centre in the cloud frame (for 'camera')
      weight_antipodal: 0.5  # confidence weight of antipodality
      weight_support: 0.3  # confidence weight of contact support
      weight_clearance: 0.2  # confidence weight of clearance
      weight_centre: 0.0  # confidence weight of closeness to the object's centroid (torque)
      clearance_ref: 0.01  # clearance (m) at which the clearance term is 1
      rim_grasps: true  # also pinch a dish (a plate) over its lip
      rim_max_wall_tilt_deg: 45.0  # ... when its inner wall leans at most this far from the vertical
      rim_hand_tilt_deg: 25.0  # a rim pinch turns this far about the lip's tangent, closing outwards and down (deg; 0: straight down)
    anygrasp:
      checkpoint_path: ""  # AnyGrasp SDK checkpoint (licensed; backend anygrasp)
      max_gripper_width: 0.08  # SDK opening limit (m, <= 0.1)
      gripper_height: 0.03  # SDK gripper height (m)
      top_down_grasp: false  # SDK: top-down grasps only
      workspace_margin: 0.1  # margin (m) around the target for the SDK's lims
      apply_object_mask: true  # SDK get_grasp flag
      dense_grasp: false  # SDK get_grasp flag
      collision_detection: true  # SDK get_grasp flag
      steering_argument: ""  # get_grasp keyword taking the affordance mask, if the SDK has one
      recheck_collisions: true  # re-check SDK grasps with the project's collision model
