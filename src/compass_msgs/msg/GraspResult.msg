# The stack's decision for one intent on one frame.

# A grasp was found on the target object.
uint8 OK=0
# The intent fits no object in view: the model abstained; no grasp is proposed.
uint8 NO_TARGET=1
# A target was found but no collision-free, reachable grasp exists on it.
uint8 NO_GRASP=2
# Processing failed; reason says why.
uint8 ERROR=3

# Frame of the grasp pose and the stamp of the colour image the decision comes from.
std_msgs/Header header
# One of the constants above.
uint8 status
# Human-readable explanation of the status, e.g. "max affordance 0.03 < threshold 0.2".
string reason
# The intent the decision answers.
string intent
# Instance id of the chosen object, -1 when status is NO_TARGET or ERROR.
int32 target_instance
# Detector label of the chosen object, empty when there is none.
string target_label
# True only when status is OK; grasp is meaningful only then.
bool has_grasp
# The best grasp (pose in header.frame_id) when has_grasp.
GraspCandidate grasp
