# One parallel-jaw grasp in the graspnetAPI / AnyGrasp convention.
# Gripper frame: x = approach direction, y = closing direction, origin midway between the two contacts;
# the finger tips are at x = +depth.

# Pose of the gripper frame in the header's frame.
geometry_msgs/Pose pose
# Instance id of the object the grasp is on (ObjectCloud.instance_id), -1 if unknown.
int32 object_id
# Final ranking score: grasp_score x affordance.
float32 score
# Geometric grasp confidence in [0, 1] (antipodality, contact support, clearance; or the SDK's score).
float32 grasp_score
# Affordance at the grasp in [0, 1]: mean affordance of the target points between the fingers.
float32 affordance
# Opening between the fingers needed by the grasp, metres.
float32 width
# Finger height along the gripper z axis, metres.
float32 height
# Depth of the fingers past the contact points along approach, metres.
float32 depth
