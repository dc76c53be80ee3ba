# All objects segmented in one camera frame.

# Camera optical frame and the stamp of the colour image; copied from the input image unchanged.
std_msgs/Header header
# The segmented objects, in no particular order; may be empty when the workspace holds nothing.
ObjectCloud[] objects
# Whole-scene cloud (objects and support surface, down-sampled) for grasp collision checks; may be empty.
sensor_msgs/PointCloud2 scene
