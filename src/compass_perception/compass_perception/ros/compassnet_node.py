"""compassnet_node: per-object clouds + an intent -> per-point affordance, per-instance scores, a target or abstention.

Subscriptions: /compass/objects (compass_msgs/ObjectCloudArray, reliable) and /intent (std_msgs/String,
transient local, so a node started late still gets the last intent). An empty or whitespace intent is
refused with a log line and the previous intent stays in force.
Publications (reliable, depth 10): /compass/affordance (compass_msgs/AffordanceCloud: camera-frame points
with fields affordance and instance, instance ids/scores/labels, target instance or -1, the scene cloud
passed through) and /compass/affordance_cloud (sensor_msgs/PointCloud2 coloured by affordance, for RViz).

The model loads once at start (a missing or broken checkpoint is logged; the node stays up). Inference
runs on a worker thread on the latest objects and intent whenever either changes; inputs superseded
before the worker got to them are counted as dropped and reported every status_period seconds.
Clouds are gravity-aligned before inference (compass_perception.gravity): the model is trained on
z-up table scenes.

Parameters (read-only, defaults in config/compassnet_node.yaml): see PARAMETERS below.
"""

from __future__ import annotations

import sys
import time
import traceback
from dataclasses import dataclass

import numpy as np
import rclpy
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.node import Node
from sensor_msgs.msg import PointCloud2
from std_msgs.msg import String

from compass_msgs.msg import AffordanceCloud, ObjectCloudArray
from compass_perception import topics
from compass_perception.gravity import gravity_align, rotation_to_z
from compass_perception.ros import qos
from compass_perception.ros.common import LatestWorker, Specs, check_values, declare_all, parse_cli, spin
from compass_perception.ros.conversions import ConversionError, cloud_to_msg, msg_to_cloud
from compass_perception.visualize import heat_colors

NODE_NAME = "compassnet_node"

DEFAULTS: dict[str, object] = {
    "checkpoint": "",
    "device": "cpu",
    "torch_threads": 2,
    "abstain_threshold": -1.0,
    "gravity_alignment": "scene_plane",
    "up_vector": [0.0, -1.0, 0.0],
    "min_object_points": 10,
    "status_period": 5.0,
}

PARAMETERS: Specs = {
    "checkpoint": ("CompassNet checkpoint directory (compass-train output); empty = the shipped checkpoint", None),
    "device": ("torch device (cpu, cuda, cuda:0)", None),
    "torch_threads": ("CPU threads of torch inference", (1, 256)),
    "abstain_threshold": ("abstain (target -1) when the max affordance is below this; -1 = the checkpoint's",
                          (-1.0, 1.0)),
    "gravity_alignment": ("how 'up' is found before inference: the scene's support plane (falling back to "
                          "up_vector), always up_vector, or no rotation", ("scene_plane", "fixed", "none")),
    "up_vector": ("up direction in the camera frame when fixed or when no plane is visible", None),
    "min_object_points": ("objects with fewer finite points are ignored", (1, 1000000)),
    "status_period": ("seconds between status lines (inputs, results, drops, errors)", (0.1, 3600.0)),
}


@dataclass(frozen=True)
class Settings:
    """Validated parameters of the node."""

    checkpoint: str
    device: str
    torch_threads: int
    abstain_threshold: float
    gravity_alignment: str
    up_vector: tuple[float, float, float]
    min_object_points: int
    status_period: float


def validate_parameters(values: dict[str, object]) -> Settings:
    """Check every parameter (range, choice, shape) and build Settings; ValueError names the problem."""
    merged = {**DEFAULTS, **values}
    check_values(merged, PARAMETERS)
    up = np.asarray(merged["up_vector"], dtype=np.float64)
    if up.shape != (3,) or not np.isfinite(up).all() or np.linalg.norm(up) < 1e-6:
        raise ValueError(f"parameter 'up_vector' must be 3 finite numbers, not all zero; got {merged['up_vector']!r}")
    merged["up_vector"] = tuple(float(v) for v in up)
    return Settings(**merged)


def affordance_message(header, intent: str, points: np.ndarray, affordance: np.ndarray, instance: np.ndarray,
                       ids: list[int], scores: list[float], labels: list[str], target: int, max_affordance: float,
                       scene: PointCloud2) -> AffordanceCloud:
    """Build the AffordanceCloud of one frame (points in the camera frame, as received)."""
    return AffordanceCloud(
        header=header, intent=intent,
        cloud=cloud_to_msg(header, points, {"affordance": affordance.astype(np.float32),
                                            "instance": instance.astype(np.int32)}),
        instance_ids=[int(i) for i in ids], instance_scores=[float(s) for s in scores],
        instance_labels=list(labels), target_instance=int(target), max_affordance=float(max_affordance),
        scene=scene,
    )


class CompassNetNode(Node):
    """The CompassNet node (see the module docstring for topics and parameters)."""

    def __init__(self) -> None:
        super().__init__(NODE_NAME)
        values, self.error = declare_all(self, DEFAULTS, PARAMETERS)
        try:
            self.settings = validate_parameters(values)
        except ValueError as exc:
            self.error = self.error or f"invalid parameters: {exc}"
            self.settings = validate_parameters({})
        self.predictor = None
        if self.error is None:
            self.predictor = self._load_model()
        self.counts = {"objects": 0, "intents": 0, "refused_intents": 0, "results": 0, "abstained": 0,
                       "failed": 0, "dropped_points": 0}
        self._last_status: tuple | None = None
        self._objects: ObjectCloudArray | None = None
        self._intent: str | None = None
        self.affordance_pub = self.create_publisher(AffordanceCloud, topics.AFFORDANCE, qos.RESULTS)
        self.cloud_pub = self.create_publisher(PointCloud2, topics.AFFORDANCE_CLOUD, qos.RESULTS)
        # Both inputs only store the latest message and wake the worker; they share one group so the
        # (objects, intent) pair handed to the worker is consistent. Inference runs on the worker thread.
        inputs = MutuallyExclusiveCallbackGroup()
        self.create_subscription(ObjectCloudArray, topics.OBJECTS, self._on_objects, qos.RESULTS,
                                 callback_group=inputs)
        self.create_subscription(String, topics.INTENT, self._on_intent, qos.LATCHED, callback_group=inputs)
        self.create_timer(self.settings.status_period, self._status, callback_group=MutuallyExclusiveCallbackGroup())
        self.worker = LatestWorker(self._process, "compassnet_worker")
        state = "ready" if self.error is None else f"NOT READY ({self.error})"
        self.get_logger().info(f"{NODE_NAME} {state}: {topics.OBJECTS} + {topics.INTENT} -> {topics.AFFORDANCE}")

    def _load_model(self):
        import torch

        from compass_perception.model.predictor import CompassPredictor, default_checkpoint

        torch.set_num_threads(self.settings.torch_threads)
        path = self.settings.checkpoint or None
        try:
            predictor = CompassPredictor.from_checkpoint(path, device=self.settings.device)
        except (OSError, ValueError, RuntimeError, KeyError) as exc:
            self.error = (f"CompassNet checkpoint {path or default_checkpoint()} could not be loaded ({exc}); "
                          "set parameter 'checkpoint' to a directory written by compass-train")
            self.get_logger().error(self.error)
            return None
        self.get_logger().info(f"CompassNet loaded from {path or default_checkpoint()} on {self.settings.device}")
        return predictor

    def _on_objects(self, msg: ObjectCloudArray) -> None:
        self.counts["objects"] += 1
        self._objects = msg
        self._wake()

    def _on_intent(self, msg: String) -> None:
        text = msg.data.strip()
        if not text:
            self.counts["refused_intents"] += 1
            self.get_logger().warning(
                f"empty intent refused; keeping the previous intent {self._intent!r}" if self._intent
                else "empty intent refused; waiting for an intent")
            return
        self.counts["intents"] += 1
        self._intent = text
        self.get_logger().info(f"intent: {text!r}")
        self._wake()

    def _wake(self) -> None:
        if self._objects is not None and self._intent is not None:
            self.worker.submit((self._objects, self._intent))

    def _process(self, item: tuple[ObjectCloudArray, str]) -> None:
        objects, intent = item
        if self.predictor is None:
            return
        try:
            msg = self._infer(objects, intent)
        except (ValueError, ConversionError) as exc:
            self.counts["failed"] += 1
            self.get_logger().warning(f"frame at {objects.header.stamp.sec}.{objects.header.stamp.nanosec:09d} "
                                      f"skipped: {exc}")
            return
        except Exception as exc:  # noqa: BLE001 - one bad frame must not stop the node
            self.counts["failed"] += 1
            self.get_logger().error(f"inference failed: {exc}\n{traceback.format_exc()}")
            return
        self.affordance_pub.publish(msg)
        self.counts["results"] += 1
        self.counts["abstained"] += int(msg.target_instance < 0)

    def _infer(self, objects: ObjectCloudArray, intent: str) -> AffordanceCloud:
        s = self.settings
        header = objects.header
        clouds, ids, labels = [], [], []
        for obj in objects.objects:
            xyz = msg_to_cloud(obj.cloud)["xyz"]
            finite = np.isfinite(xyz).all(axis=1)
            self.counts["dropped_points"] += int((~finite).sum())
            xyz = xyz[finite]
            if len(xyz) < s.min_object_points:
                self.get_logger().warning(f"object {obj.instance_id} ({obj.label}) has {len(xyz)} finite points "
                                          f"< min_object_points {s.min_object_points}; ignored")
                continue
            clouds.append(xyz)
            ids.append(int(obj.instance_id))
            labels.append(obj.label)
        if not clouds:
            self.get_logger().info(f"no usable object in the frame; abstaining for {intent!r}")
            empty = np.zeros((0, 3), np.float32)
            return affordance_message(header, intent, empty, np.zeros(0), np.zeros(0), [], [], [], -1, 0.0,
                                      objects.scene)
        points = np.concatenate(clouds)
        instance = np.concatenate([np.full(len(c), i, np.int64) for c, i in zip(clouds, ids, strict=True)])
        if s.gravity_alignment == "none":
            model_points = points
        elif s.gravity_alignment == "fixed":
            model_points = (points.astype(np.float64) @ rotation_to_z(np.array(s.up_vector)).T).astype(np.float32)
        else:
            scene = msg_to_cloud(objects.scene)["xyz"] if objects.scene.width * objects.scene.height else None
            model_points, _ = gravity_align(points, scene, s.up_vector)
        t0 = time.perf_counter()
        pred = self.predictor.predict(model_points, instance, intent)
        infer_ms = (time.perf_counter() - t0) * 1e3
        threshold = s.abstain_threshold if s.abstain_threshold >= 0 else self.predictor.config.head.abstain_threshold
        target = -1
        if pred.max_affordance >= threshold and len(pred.instance_ids):
            target = int(pred.instance_ids[int(np.argmax(pred.instance_scores))])
        score_of = dict(zip(pred.instance_ids.tolist(), pred.instance_scores.tolist(), strict=True))
        scores = [score_of.get(i, 0.0) for i in ids]
        self.get_logger().info(
            f"{intent!r}: target {target} "
            f"({labels[ids.index(target)] if target in ids else 'abstain'}), max affordance "
            f"{pred.max_affordance:.2f} (threshold {threshold:.2f}), {len(ids)} objects, {len(points)} points, "
            f"{infer_ms:.0f} ms")
        if self.cloud_pub.get_subscription_count():
            self.cloud_pub.publish(cloud_to_msg(header, points, {"affordance": pred.affordance},
                                                rgb=heat_colors(pred.affordance)))
        return affordance_message(header, intent, points, pred.affordance, instance, ids, scores, labels, target,
                                  pred.max_affordance, objects.scene)

    def _status(self) -> None:
        if self.error is not None:
            self.get_logger().error(f"CompassNet is not running: {self.error}")
        snapshot = (*self.counts.values(), self.worker.superseded)
        if snapshot != self._last_status:
            self._last_status = snapshot
            c = self.counts
            self.get_logger().info(
                f"inputs: objects {c['objects']}, intents {c['intents']} (refused {c['refused_intents']}); "
                f"results {c['results']} (abstained {c['abstained']}), dropped {self.worker.superseded}, "
                f"failed {c['failed']}, non-finite points dropped {c['dropped_points']}")

    def destroy_node(self) -> None:
        """Stop the worker thread, then the node."""
        self.worker.stop()
        super().destroy_node()


def main(args: list[str] | None = None) -> None:
    """Run the node (ros2 run compass_perception compassnet_node [--ros-args ...])."""
    argv = sys.argv if args is None else args
    parse_cli(argv, NODE_NAME, f"CompassNet node: {topics.OBJECTS} + {topics.INTENT} -> {topics.AFFORDANCE}.",
              DEFAULTS, PARAMETERS, "config/compassnet_node.yaml")
    rclpy.init(args=argv)
    spin(CompassNetNode())


if __name__ == "__main__":
    main()
