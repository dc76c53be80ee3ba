# Defaults of perception_node (compass_perception.ros.perception_node); the same values are the
# code defaults (PerceptionConfig and NODE_DEFAULTS), and a test keeps the two equal. Edit a copy
# and pass it with --ros-args --params-file <file>, or to compass-perceive --params-file <file>.
perception_node:
  ros__parameters:
    slop: 0.05  # max stamp difference (s) between colour, CameraInfo and depth of one frame
    queue_size: 10  # messages kept per input stream while waiting for a match
    use_depth: true  # subscribe the depth image (needed by depth_source 'sensor')
    publish_debug_image: false  # publish the colour image with masks and boxes drawn
    publish_scene: true  # fill ObjectCloudArray.scene with the down-sampled scene cloud
    status_period: 5.0  # seconds between status lines (frame and drop counts, errors)
    depth_median_range: [0.1, 10.0]  # [low, high] m the median valid depth must fall in; outside: refused as a likely unit error
    segmenter: "geometric"  # segmentation backend
    depth_source: "sensor"  # depth source
    points_per_object: 2048  # points per object cloud handed on (a seeded uniform subset, as training draws them)
    max_object_candidates: 4096  # points per object kept (random subset) before the outlier filter
    min_object_points: 30  # objects with fewer points after filtering are dropped
    scene_pixel_stride: 4  # pixel stride of the scene cloud
    scene_voxel_size: 0.01  # voxel size (m) of the scene cloud
    seed: 0  # seed of the random subsets (reproducible clouds)
    workspace:
      x_min: -1.0  # workspace box, camera frame (m): x min
      x_max: 1.0  # workspace box, camera frame (m): x max
      y_min: -1.0  # workspace box, camera frame (m): y min
      y_max: 1.0  # workspace box, camera frame (m): y max
      z_min: 0.1  # workspace box, camera frame (m): z (depth) min
      z_max: 2.0  # workspace box, camera frame (m): z (depth) max
    outliers:
      method: "statistical"  # per-object outlier filter
      nb_neighbors: 20  # statistical filter: neighbours per point
      std_ratio: 2.0  # statistical filter: standard deviations kept
      radius: 0.01  # radius filter: radius (m)
      min_neighbors: 5  # radius filter: neighbours needed within the radius
    geometric:
      pixel_stride: 0  # region-growing pixel stride; 0 = width // 320
      plane_distance: 0.004  # RANSAC plane inlier distance (m); higher points are objects
      plane_iterations: 200  # RANSAC iterations
      plane_max_points: 30000  # RANSAC runs on at most this many points
      plane_candidates: 3  # planes peeled off; the table is the largest upright one
      up_hint: [0.0, -0.7071, -0.7071]  # camera-frame direction the table normal is expected near (x, y, z)
      max_tilt_deg: 60.0  # largest angle (deg) between a table's normal and up_hint
      box_x_min: -0.6  # table box (m), table frame: x min (x along the camera's x)
      box_x_max: 0.6  # table box (m), table frame: x max
      box_y_min: -0.6  # table box (m), table frame: y min (y away from the camera)
      box_y_max: 0.6  # table box (m), table frame: y max
      box_height: 0.4  # regions reaching higher (m) above the table are not on it (an arm)
      cluster_eps: 0.004  # largest gap (m) between neighbouring points of one surface, plus gap_spacings
      gap_spacings: 2.0  # grid spacings added to cluster_eps at each point's depth
      concave_deg: 20.0  # concave creases sharper than this (deg) separate regions (merge_model may join them again)
      colour_distance: 15.0  # Lab colour edge that separates regions on the table plane or at gentle folds; 0 = off
      colour_concave_deg: 10.0  # fold (deg) that separates across a colour edge
      crease_chroma: 0.0  # a crease is cut only where hue changes by more (Lab a-b); 0 = always
      table_chroma: 12.0  # on-plane points of another hue than the table's are object points; 0 = off
      table_lightness: 20.0  # on-plane points darker/lighter than the table that connect to object points are object points; 0 = off
      absorb_pixels: 800  # smaller regions join the neighbour they border most
      fragment_radius: 0.02  # smaller regions bordering none join the nearest within this (m); 0 = off
      min_cluster_pixels: 200  # regions covering fewer pixels are dropped
      max_clusters: 32  # at most this many objects per frame (largest first)
      seed: 0  # RANSAC seed
      overhang_height: 0.02  # a region this high above the plane with free space seen beneath it is a part (a handle) and joins its nearest region (m; 0 = off)
      attach_distance: 0.05  # farthest gap (m) from an overhanging part to the object it joins
      piece_gap: 0.05  # same-colour regions apart in the image, gap level with them (not seen through), closer than this (m) are one object; 0 = off
      occluded_gap: 0.10  # the same when a nearer region hides the gap (a handle behind a can), up to this (m)
      piece_chroma: 8.0  # their median Lab a-b must agree within this; 0 = off
      merge_model: "default"  # learned model joining adjacent regions of one object: "default" = shipped, a folder, "" = off
      boundary_model: "default"  # learned boundary network cutting grid edges between objects, informing merge_model: "default" = shipped, a folder, "" = off
      boundary_cut: 0.3  # grid edges the boundary network gives a lower one-object probability are cut
    grounded_sam:
      grounding_dino_path: ""  # local GroundingDINO directory (save_pretrained layout)
      sam_path: ""  # local SAM directory (save_pretrained layout)
      phrases: ["object"]  # object phrases to detect, e.g. [knife, scissors, cup]
      box_threshold: 0.35  # detector box confidence threshold
      text_threshold: 0.25  # detector phrase confidence threshold
      nms_iou: 0.5  # class-agnostic NMS IoU
      max_detections: 20  # at most this many boxes per frame
      sam_box_batch: 8  # boxes per SAM mask-decoder call
      min_mask_pixels: 20  # masks with fewer pixels are dropped
      device: "cpu"  # torch device of the detector and SAM (cpu, cuda, cuda:0)
    depth_anything:
      depth_anything_path: ""  # local metric Depth Anything directory
      max_depth: 0.0  # metric head maximum (m); 0 = the checkpoint's
      device: "cpu"  # torch device of Depth Anything
