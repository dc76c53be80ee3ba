# One segmented object seen by the camera, as a point cloud in the camera frame.

# Camera optical frame (frame_id) and the stamp of the colour image the object was segmented from.
std_msgs/Header header
# Id of the instance within its frame; unique within one ObjectCloudArray, >= 0.
int32 instance_id
# Detector label: the open-vocabulary phrase that matched (grounded_sam) or "object" (geometric).
string label
# Detector confidence in [0, 1]; 1.0 for the geometric segmenter.
float32 score
# Pixel box in the colour image, [u0, v0, u1, v1]; u1 and v1 are exclusive.
int32[4] bbox
# Mask pixels that became points (before sampling); lets a consumer judge how much was seen.
uint32 n_mask_pixels
# Centre of the object's points, metres, camera frame.
geometry_msgs/Point centroid
# The object's points: fields x, y, z (float32, metres, camera frame) and rgb (float32-packed, optional).
sensor_msgs/PointCloud2 cloud
