# Grasp candidates of one frame, sorted by score, best first.

# Frame of the poses and the stamp of the colour image they come from.
std_msgs/Header header
# The intent the affordance used for ranking was computed for.
string intent
# Candidates sorted by descending score.
GraspCandidate[] candidates
