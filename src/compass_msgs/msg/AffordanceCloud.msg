# CompassNet's answer for one intent on the objects of one frame.

# Camera optical frame and the stamp of the colour image the objects came from.
std_msgs/Header header
# The intent text the affordance was computed for.
string intent
# Per-point result: fields x, y, z (float32, metres, camera frame), affordance (float32 in [0, 1])
# and instance (int32, the ObjectCloud.instance_id the point belongs to).
sensor_msgs/PointCloud2 cloud
# Instance ids present in the cloud, in the order of instance_scores.
int32[] instance_ids
# Per-instance relevance to the intent in [0, 1] (the model's instance score), same order as instance_ids.
float32[] instance_scores
# Detector labels of the instances, same order as instance_ids.
string[] instance_labels
# Instance the intent selects, or -1 when the model abstains (no object fits the intent).
int32 target_instance
# Largest per-point affordance of the frame; abstention happens when it is below the node's threshold.
float32 max_affordance
# Whole-scene cloud passed through from the perception stage, for collision checks; may be empty.
sensor_msgs/PointCloud2 scene
