"""perception_node: colour (+ depth) frames in, one point cloud per object out (a thin shell on Perceiver).

Subscriptions (sensor-data QoS): /camera/color/image_raw (rgb8, bgr8, rgba8, bgra8, mono8),
/camera/color/camera_info, and /camera/depth/image_raw (16UC1 mm or 32FC1 m, registered to colour) when
``use_depth`` is true. Frames are matched by stamp (``slop`` seconds, compass_perception.sync).
Publications (reliable, depth 10): /compass/objects (compass_msgs/ObjectCloudArray, the colour image's
header) and, with ``publish_debug_image``, /compass/perception/debug_image (rgb8, masks drawn).

Only the latest matched frame is processed, on a worker thread of its own, so subscription callbacks
never wait for inference; frames superseded or unmatched are counted as dropped and the counts are
logged every ``status_period`` seconds. A frame that cannot be used (CameraInfo of another size, an
unknown encoding, depth with no valid pixel, an empty image) is logged with the reason, counted and
skipped, and published as an ERROR GraspResult with the reason on /compass/perception/rejected (grasp_node
forwards it), so a refused frame is never read as an abstention. Depth whose median valid value lies
outside ``depth_median_range`` metres is refused with the likely unit mistake named
(compass_perception.depth.sanity). Messages the middleware lost (a frame larger than the shared-memory
segment, said at start-up) are counted and logged. Unknown or invalid parameters end the process with
status 2. A lifecycle node (compass_common.ros.node): the models load on configure and are freed on
cleanup; when they cannot be loaded the configure transition fails, and the node stays up, unconfigured,
logging why every ``status_period`` seconds instead of exiting into a restart loop. Only an active node
publishes; frames that arrive while it is inactive are counted as ignored. A plain start configures and
activates (parameter ``autostart``).

Parameters: every PerceptionConfig setting under its dotted name (segmenter, depth_source,
points_per_object, geometric.*, grounded_sam.*, depth_anything.*, workspace.*, outliers.*, ...) and the
node's own (slop, queue_size, use_depth, publish_debug_image, publish_scene, status_period); all are
declared with descriptions and ranges below, defaults in config/perception_node.yaml. They are read
once at start (read-only).
"""

from __future__ import annotations

import traceback
from dataclasses import dataclass

import numpy as np
from compass_common.ros import qos
from compass_common.ros.conversions import (
    COLOR_ENCODINGS,
    array_to_image,
    camera_info_to_intrinsics,
    cloud_to_msg,
    depth_to_metres,
    image_to_array,
)
from compass_common.ros.guards import sample_size_limit
from compass_common.ros.node import CompassNode, ConfigureError, node_main
from compass_common.ros.params import check_values
from geometry_msgs.msg import Point
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from sensor_msgs.msg import CameraInfo, Image

from compass_common import topics
from compass_msgs.msg import GraspResult, ObjectCloud, ObjectCloudArray
from compass_perception.depth.sanity import check_depth_units
from compass_perception.overlay import draw_overlay
from compass_perception.perception import Perceiver, PerceptionConfig, PerceptionResult, empty_result_warning
from compass_perception.sync import ApproximateTimeSync, Match

NODE_NAME = "perception_node"

# The node's own settings (the perception settings' defaults are PerceptionConfig's).
NODE_DEFAULTS: dict[str, object] = {
    "slop": 0.05,
    "queue_size": 10,
    "use_depth": True,
    "publish_debug_image": False,
    "publish_scene": True,
    "status_period": 5.0,
    "depth_median_range": [0.1, 10.0],
}

# name -> (description, range): range is (low, high) for numbers, a tuple of choices for strings, or None.
PARAMETERS: dict[str, tuple[str, object]] = {
    "slop": ("max stamp difference (s) between colour, CameraInfo and depth of one frame", (0.0, 1.0)),
    "queue_size": ("messages kept per input stream while waiting for a match", (1, 100)),
    "use_depth": ("subscribe the depth image (needed by depth_source 'sensor')", None),
    "publish_debug_image": ("publish the colour image with masks and boxes drawn", None),
    "publish_scene": ("fill ObjectCloudArray.scene with the down-sampled scene cloud", None),
    "status_period": ("seconds between status lines (frame and drop counts, errors)", (0.1, 3600.0)),
    "depth_median_range": ("[low, high] m the median valid depth must fall in; outside, the frame is refused "
                           "as a likely unit error (mm as m)", (0.0, 100000.0)),
    "segmenter": ("segmentation backend", ("geometric", "grounded_sam")),
    "depth_source": ("depth source", ("sensor", "depth_anything")),
    "points_per_object": ("farthest-point samples per object cloud", (1, 100000)),
    "max_object_candidates": ("points per object kept (random subset) before outlier filter and FPS",
                              (1, 1000000)),
    "min_object_points": ("objects with fewer points after filtering are dropped", (1, 100000)),
    "scene_pixel_stride": ("pixel stride of the scene cloud", (1, 64)),
    "scene_voxel_size": ("voxel size (m) of the scene cloud", (0.0005, 1.0)),
    "seed": ("seed of the random subsets (reproducible clouds)", (0, 2**31 - 1)),
    "workspace.x_min": ("workspace box, camera frame (m): x min", (-100.0, 100.0)),
    "workspace.x_max": ("workspace box, camera frame (m): x max", (-100.0, 100.0)),
    "workspace.y_min": ("workspace box, camera frame (m): y min", (-100.0, 100.0)),
    "workspace.y_max": ("workspace box, camera frame (m): y max", (-100.0, 100.0)),
    "workspace.z_min": ("workspace box, camera frame (m): z (depth) min", (0.0, 100.0)),
    "workspace.z_max": ("workspace box, camera frame (m): z (depth) max", (0.0, 100.0)),
    "outliers.method": ("per-object outlier filter", ("statistical", "radius", "none")),
    "outliers.nb_neighbors": ("statistical filter: neighbours per point", (1, 1000)),
    "outliers.std_ratio": ("statistical filter: standard deviations kept", (0.01, 100.0)),
    "outliers.radius": ("radius filter: radius (m)", (0.0001, 1.0)),
    "outliers.min_neighbors": ("radius filter: neighbours needed within the radius", (1, 1000)),
    "geometric.pixel_stride": ("region-growing pixel stride; 0 = width // 320", (0, 16)),
    "geometric.plane_distance": ("RANSAC plane inlier distance (m); higher points are objects", (0.0001, 1.0)),
    "geometric.plane_iterations": ("RANSAC iterations", (1, 100000)),
    "geometric.plane_max_points": ("RANSAC runs on at most this many points", (3, 10000000)),
    "geometric.plane_candidates": ("planes peeled off; the table is the largest upright one", (1, 10)),
    "geometric.up_hint": ("camera-frame direction the table normal is expected near (x, y, z)", None),
    "geometric.max_tilt_deg": ("largest angle (deg) between a table's normal and up_hint", (0.0, 180.0)),
    "geometric.box_x_min": ("table box (m), table frame: x min (x along the camera's x)", (-100.0, 100.0)),
    "geometric.box_x_max": ("table box (m), table frame: x max", (-100.0, 100.0)),
    "geometric.box_y_min": ("table box (m), table frame: y min (y away from the camera)", (-100.0, 100.0)),
    "geometric.box_y_max": ("table box (m), table frame: y max", (-100.0, 100.0)),
    "geometric.box_height": ("regions reaching higher (m) above the table are not on it (an arm)", (0.001, 100.0)),
    "geometric.cluster_eps": ("largest gap (m) between neighbouring points of one surface, plus gap_spacings",
                              (0.0001, 1.0)),
    "geometric.gap_spacings": ("grid spacings added to cluster_eps at each point's depth", (0.0, 100.0)),
    "geometric.concave_deg": ("concave creases sharper than this (deg) separate regions (merge_model may join "
                              "them again)", (0.0, 180.0)),
    "geometric.colour_distance": ("Lab colour edge that separates regions on the table plane or at gentle folds; "
                                  "0 = off", (0.0, 300.0)),
    "geometric.colour_concave_deg": ("fold (deg) that separates across a colour edge", (0.0, 180.0)),
    "geometric.crease_chroma": ("a crease is cut only where hue changes by more (Lab a-b); 0 = always",
                                (0.0, 300.0)),
    "geometric.table_chroma": ("on-plane points of another hue than the table's are object points; 0 = off",
                               (0.0, 300.0)),
    "geometric.table_lightness": ("on-plane points darker or lighter than the table by more (Lab L) that connect "
                                  "to object points are object points (a dark spoon lying flat); 0 = off",
                                  (0.0, 100.0)),
    "geometric.absorb_pixels": ("smaller regions join the neighbour they border most", (1, 10000000)),
    "geometric.fragment_radius": ("smaller regions bordering none join the nearest within this (m); 0 = off",
                                  (0.0, 1.0)),
    "geometric.min_cluster_pixels": ("regions covering fewer pixels are dropped", (1, 10000000)),
    "geometric.max_clusters": ("at most this many objects per frame (largest first)", (1, 1000)),
    "geometric.seed": ("RANSAC seed", (0, 2**31 - 1)),
    "geometric.overhang_height": ("a region this high above the plane with free space seen beneath it is a part "
                                  "(a handle) and joins its nearest region (m; 0 = off)", (0.0, 10.0)),
    "geometric.attach_distance": ("farthest gap (m) from an overhanging part to the object it joins", (0.0, 10.0)),
    "geometric.piece_gap": ("same-colour regions apart in the image whose gap is level with them and not seen "
                            "through, closer than this (m), are one object; 0 = off", (0.0, 1.0)),
    "geometric.occluded_gap": ("the same when a nearer region hides the gap (a handle behind a can), up to this "
                               "(m)", (0.0, 1.0)),
    "geometric.piece_chroma": ("pieces joined must agree in median Lab a-b within this; 0 = off", (0.0, 100.0)),
    "geometric.merge_model": ("learned model joining adjacent regions of one object: \"default\" = shipped, a "
                              "folder, \"\" = off", None),
    "geometric.boundary_model": ("learned boundary network that cuts grid edges between objects and informs "
                                 "merge_model: \"default\" = shipped, a folder, \"\" = off", None),
    "geometric.boundary_cut": ("grid edges the boundary network gives a lower one-object probability are cut",
                               (0.0, 0.999)),
    "grounded_sam.grounding_dino_path": ("local GroundingDINO directory (save_pretrained layout)", None),
    "grounded_sam.sam_path": ("local SAM directory (save_pretrained layout)", None),
    "grounded_sam.phrases": ("object phrases to detect, e.g. [knife, scissors, cup]", None),
    "grounded_sam.box_threshold": ("detector box confidence threshold", (0.0, 1.0)),
    "grounded_sam.text_threshold": ("detector phrase confidence threshold", (0.0, 1.0)),
    "grounded_sam.nms_iou": ("class-agnostic NMS IoU", (0.0, 1.0)),
    "grounded_sam.max_detections": ("at most this many boxes per frame", (1, 1000)),
    "grounded_sam.sam_box_batch": ("boxes per SAM mask-decoder call", (1, 1000)),
    "grounded_sam.min_mask_pixels": ("masks with fewer pixels are dropped", (1, 10000000)),
    "grounded_sam.device": ("torch device of the detector and SAM (cpu, cuda, cuda:0)", None),
    "depth_anything.depth_anything_path": ("local metric Depth Anything directory", None),
    "depth_anything.max_depth": ("metric head maximum (m); 0 = the checkpoint's", (0.0, 1000.0)),
    "depth_anything.device": ("torch device of Depth Anything", None),
}


@dataclass(frozen=True)
class NodeSettings:
    """Validated settings of the node: the perception config and the node's own options."""

    perception: PerceptionConfig
    slop: float
    queue_size: int
    use_depth: bool
    publish_debug_image: bool
    publish_scene: bool
    status_period: float
    depth_median_range: tuple[float, float]


def default_parameters() -> dict[str, object]:
    """Every parameter's default: the node's own plus PerceptionConfig's (the one source of each)."""
    return {**NODE_DEFAULTS, **PerceptionConfig().flat()}


def validate_parameters(values: dict[str, object]) -> NodeSettings:
    """Check parameter values (ranges, choices, consistency) and build NodeSettings; ValueError names the problem."""
    merged = {**default_parameters(), **values}
    check_values(merged, PARAMETERS, default_parameters())
    node = {k: merged[k] for k in NODE_DEFAULTS}
    low_high = tuple(float(v) for v in node["depth_median_range"])
    if len(low_high) != 2 or not low_high[0] < low_high[1]:
        raise ValueError(f"parameter 'depth_median_range' must be [low, high] with low < high, got {low_high}")
    node["depth_median_range"] = low_high
    perception = PerceptionConfig.from_flat({k: v for k, v in merged.items() if k not in NODE_DEFAULTS})
    if perception.depth_source == "sensor" and not node["use_depth"]:
        raise ValueError("depth_source 'sensor' needs use_depth true (or set depth_source 'depth_anything')")
    return NodeSettings(perception=perception, **node)


def _stamp_ns(msg) -> int:
    return int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec)


class PerceptionNode(CompassNode):
    """The perception node (see the module docstring for topics and parameters)."""

    NAME = NODE_NAME
    NOT_RUNNING = "perception is not running"

    def __init__(self) -> None:
        super().__init__(default_parameters(), PARAMETERS, validate_parameters)
        self.perceiver: Perceiver | None = None
        self.counts = {"received": 0, "processed": 0, "unmatched": 0, "rejected": 0, "depth_units": 0,
                       "failed": 0, "empty": 0}
        self._last_counts: tuple | None = None
        self._matched = self._matched_at_status = 0  # matched frames, and their count at the last status
        self.sync: ApproximateTimeSync | None = None

    def load(self) -> None:
        """Build the segmenter and depth source (ConfigureError names the missing weights)."""
        try:
            self.perceiver = Perceiver(self.settings.perception)
        except (OSError, ValueError) as exc:  # MissingWeightsError is an OSError
            raise ConfigureError(f"perception models could not be loaded: {exc}") from exc

    def release(self) -> None:
        """Drop the models."""
        self.perceiver = None

    def create_interfaces(self) -> None:
        """Objects, rejected-frame and debug-image publishers; the camera subscriptions and their matcher."""
        settings = self.settings
        streams = ["color", "info"] + (["depth"] if settings.use_depth else [])
        self.sync = ApproximateTimeSync(streams, settings.slop, settings.queue_size)
        self.objects_pub = self.publisher(ObjectCloudArray, topics.OBJECTS, qos.RESULTS)
        self.debug_pub = (self.publisher(Image, topics.PERCEPTION_DEBUG_IMAGE, qos.RESULTS)
                          if settings.publish_debug_image else None)
        self.rejected_pub = self.publisher(GraspResult, topics.PERCEPTION_REJECTED, qos.RESULTS)
        # Input callbacks only queue messages (cheap); they share one group. Inference runs on the worker
        # thread, the status timer in a group of its own, so neither waits for the other.
        inputs = MutuallyExclusiveCallbackGroup()
        limit, limit_note = sample_size_limit()
        hint = f"; {limit_note}" if limit else ""
        for stream, topic, kind in (("color", topics.COLOR_IMAGE, Image), ("info", topics.CAMERA_INFO, CameraInfo),
                                    ("depth", topics.DEPTH_IMAGE, Image)):
            if stream in streams:
                self.subscription(kind, topic, lambda m, s=stream: self._on(s, m), qos.SENSOR,
                                  callback_group=inputs, event_callbacks=self.lost.callbacks(topic, hint))
        if limit:
            self.get_logger().info(f"transport: {limit_note}")

    def ready_line(self) -> str:
        """Backends, inputs and output."""
        cfg, streams = self.settings.perception, list(self.sync.pending()) if self.sync else []
        return (f"segmenter={cfg.segmenter} depth_source={cfg.depth_source} inputs={streams} "
                f"slop={self.settings.slop}s -> {topics.OBJECTS}")

    def _on(self, stream: str, msg) -> None:
        if stream == "color":
            if not self.accepting("colour frame"):
                return
            self.counts["received"] += 1
        elif not self.active:  # counted once per frame, by its colour image
            return
        dropped_before = self.sync.dropped
        match = self.sync.add(stream, _stamp_ns(msg), msg)
        self.counts["unmatched"] += self.sync.dropped - dropped_before
        if match is None:
            return
        self._matched += 1
        self.worker.submit(match)

    def process(self, match: Match) -> None:
        """Perceive one matched frame and publish its objects (or its rejection)."""
        color = match.messages["color"]
        perceiver = self.perceiver
        if perceiver is None:
            return
        try:
            rgb = image_to_array(color, COLOR_ENCODINGS)
            if rgb.ndim == 2:
                rgb = np.repeat(rgb[..., None], 3, axis=2)
            intrinsics = camera_info_to_intrinsics(match.messages["info"])
            depth = depth_to_metres(match.messages["depth"]) if "depth" in match.messages else None
            if depth is not None:
                verdict = check_depth_units(depth, self.settings.depth_median_range)
                if not verdict.ok:
                    self.counts["depth_units"] += 1
                    raise ValueError(f"depth unit error: {verdict.message}")
            result = perceiver.process(rgb, depth, intrinsics)
        except ValueError as exc:  # ConversionError and every input check of the core
            self.counts["rejected"] += 1
            if self.may_publish("rejection"):
                self.rejected_pub.publish(GraspResult(header=color.header, status=GraspResult.ERROR,
                                                      target_instance=-1,
                                                      reason=f"frame rejected by perception_node: {exc}"))
            self.log_once_per_period(f"bad:{type(exc).__name__}:{str(exc)[:40]}",
                                     f"frame at {_stamp_ns(color) / 1e9:.3f} s rejected: {exc}")
            return
        except Exception as exc:  # noqa: BLE001 - one bad frame must not stop the node
            self.counts["failed"] += 1
            self.log_once_per_period(f"fail:{type(exc).__name__}",
                                     f"frame processing failed: {exc}\n{traceback.format_exc()}", error=True)
            return
        why = empty_result_warning(result, perceiver)
        if why is not None:  # published all the same (downstream abstains), but never silently
            self.counts["empty"] += 1
            self.log_once_per_period("empty", f"frame at {_stamp_ns(color) / 1e9:.3f} s: {why}")
        if not self.may_publish("objects"):
            return
        self.objects_pub.publish(self._to_msg(color.header, result))
        if self.debug_pub is not None:
            self.debug_pub.publish(array_to_image(draw_overlay(rgb, result.objects), "rgb8", color.header))
        self.counts["processed"] += 1

    def _to_msg(self, header, result: PerceptionResult) -> ObjectCloudArray:
        out = ObjectCloudArray(header=header)
        for obj in result.objects:
            c = obj.centroid
            out.objects.append(ObjectCloud(
                header=header, instance_id=obj.instance_id, label=obj.label, score=float(obj.score),
                bbox=[int(x) for x in obj.bbox], n_mask_pixels=obj.n_mask_pixels,
                centroid=Point(x=float(c[0]), y=float(c[1]), z=float(c[2])),
                cloud=cloud_to_msg(header, obj.points, rgb=obj.colors),
            ))
        if self.settings.publish_scene:
            out.scene = cloud_to_msg(header, result.scene_points)
        else:
            out.scene = cloud_to_msg(header, np.zeros((0, 3), np.float32))
        return out

    def status_line(self) -> str:
        """Frame counts: received, processed, dropped (unmatched, superseded), rejected, failed, lost, empty."""
        superseded, lost = self.superseded, self.lost.total
        snapshot = (*self.counts.values(), superseded, lost)
        if snapshot != self._last_counts and self.sync is not None:
            previous = dict(zip(self.counts, self._last_counts or (0,) * len(self.counts), strict=False))
            self._last_counts = snapshot
            if self.counts["received"] > previous["received"] and self._matched == self._matched_at_status:
                self._explain_no_match()
            self._matched_at_status = self._matched
        c = self.counts
        return (f"frames: received {c['received']}, processed {c['processed']}, dropped "
                f"{c['unmatched'] + superseded} (unmatched {c['unmatched']}, superseded {superseded}), "
                f"rejected {c['rejected']} (depth unit {c['depth_units']}), failed {c['failed']}, lost {lost}; "
                f"processed with no object {c['empty']}")

    def _explain_no_match(self) -> None:
        """Colour frames arrive but none matched this period: say which input is missing or late."""
        topic = {"info": topics.CAMERA_INFO, "depth": topics.DEPTH_IMAGE}
        silent = [s for s, n in self.sync.pending().items() if s != "color" and n == 0]
        if silent:
            self.get_logger().warning(
                "colour frames arrive but no frame could be matched: nothing received on "
                + ", ".join(topic[s] for s in silent)
                + (" (set use_depth false with depth_source depth_anything for RGB only)" if "depth" in silent
                   else "")
            )
        else:
            self.get_logger().warning(
                f"colour frames arrive but none matched: the input stamps differ by more than slop "
                f"({self.sync.slop_ns / 1e9:g} s)"
            )

def main(args: list[str] | None = None) -> None:
    """Run the node (ros2 run compass_perception perception_node [--ros-args ...])."""
    node_main(PerceptionNode, args, f"Compass perception node: {topics.COLOR_IMAGE} + {topics.CAMERA_INFO} "
              f"[+ {topics.DEPTH_IMAGE}] -> compass_msgs/ObjectCloudArray on {topics.OBJECTS}.",
              default_parameters(), PARAMETERS, "config/perception_node.yaml")


if __name__ == "__main__":
    main()
