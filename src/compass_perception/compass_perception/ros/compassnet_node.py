"""compassnet_node: per-object clouds + an intent -> per-point affordance, per-instance scores, a target or abstention.

Subscriptions: /compass/objects (compass_msgs/ObjectCloudArray, reliable) and /intent (std_msgs/String,
transient local, so a node started late still gets the last intent). An empty or whitespace intent, or
one longer than ``max_intent_chars``, is refused with a log line and the previous intent stays in force;
intents are logged with control and bidi characters escaped. Messages the middleware lost on either
input are counted and logged.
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
from compass_perception.affordance import AffordanceConfig, AffordanceResult, AffordanceStage, ObjectInput
from compass_perception.ros import qos
from compass_perception.ros.common import (
    LatestWorker,
    LostMessages,
    Specs,
    check_intent,
    check_values,
    declare_and_validate,
    parse_cli,
    printable,
    spin,
)
from compass_perception.ros.conversions import ConversionError, cloud_to_msg, msg_to_cloud
from compass_perception.visualize import heat_colors

NODE_NAME = "compassnet_node"

DEFAULTS: dict[str, object] = {
    "checkpoint": "",
    "text_encoder_path": "",
    "device": "cpu",
    "torch_threads": 1,
    "abstain_threshold": -1.0,
    "gravity_alignment": "scene_plane",
    "up_vector": [0.0, -1.0, 0.0],
    "min_object_points": 10,
    "max_intent_chars": 300,
    "status_period": 5.0,
}

PARAMETERS: Specs = {
    "checkpoint": ("CompassNet checkpoint directory (compass-train output) or the name of a shipped one "
                   "(compassnet, compassnet_small_partial); empty = compassnet, the default", None),
    "text_encoder_path": ("local directory of the checkpoint's text encoder when it was trained with one "
                          "outside the packages (model.text.kind hf); empty = the path in its config", None),
    "device": ("torch device (cpu, cuda, cuda:0)", None),
    "torch_threads": ("CPU threads of torch inference; 1 unless CompassNet has cores to itself (on a busy "
                      "2-core machine 2 threads made inference 20x slower)", (1, 256)),
    "abstain_threshold": ("abstain (target -1) when the max affordance is below this; -1 = the checkpoint's",
                          (-1.0, 1.0)),
    "gravity_alignment": ("how 'up' is found before inference: the scene's support plane (falling back to "
                          "up_vector), always up_vector, or no rotation", ("scene_plane", "fixed", "none")),
    "up_vector": ("up direction in the camera frame when fixed or when no plane is visible", None),
    "min_object_points": ("objects with fewer finite points are ignored", (1, 1000000)),
    "max_intent_chars": ("longer intents are refused (the previous one stays in force)", (1, 100000)),
    "status_period": ("seconds between status lines (inputs, results, drops, errors)", (0.1, 3600.0)),
}


@dataclass(frozen=True)
class Settings:
    """Validated parameters: the CompassNet stage's config and the node's own."""

    stage: AffordanceConfig
    torch_threads: int
    max_intent_chars: int
    status_period: float


def validate_parameters(values: dict[str, object]) -> Settings:
    """Check every parameter (range, choice, shape) and build Settings; ValueError names the problem."""
    merged = {**DEFAULTS, **values}
    check_values(merged, PARAMETERS)
    node_keys = ("torch_threads", "max_intent_chars", "status_period")
    stage = {k: v for k, v in merged.items() if k not in node_keys}
    stage["up_vector"] = tuple(float(v) for v in np.asarray(stage["up_vector"], dtype=np.float64).reshape(-1))
    return Settings(stage=AffordanceConfig(**stage), **{k: merged[k] for k in node_keys})


def affordance_message(header, intent: str, res: AffordanceResult, scene: PointCloud2) -> AffordanceCloud:
    """Build the AffordanceCloud of one frame (points in the camera frame, as received)."""
    return AffordanceCloud(
        header=header, intent=intent,
        cloud=cloud_to_msg(header, res.points, {"affordance": res.affordance.astype(np.float32),
                                                "instance": res.instance.astype(np.int32)}),
        instance_ids=[int(i) for i in res.instance_ids], instance_scores=[float(v) for v in res.instance_scores],
        instance_labels=list(res.labels), target_instance=int(res.target_instance),
        max_affordance=float(res.max_affordance), scene=scene,
    )


class CompassNetNode(Node):
    """The CompassNet node (see the module docstring for topics and parameters)."""

    def __init__(self) -> None:
        super().__init__(NODE_NAME)
        settings, self.error = declare_and_validate(self, DEFAULTS, PARAMETERS, validate_parameters)
        self.settings = settings or validate_parameters({})  # defaults keep the node up to report the error
        self.stage = None
        if self.error is None:
            self.stage = self._load_model()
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
        self.lost = LostMessages(self, self.settings.status_period)
        self.create_subscription(ObjectCloudArray, topics.OBJECTS, self._on_objects, qos.RESULTS,
                                 callback_group=inputs, event_callbacks=self.lost.callbacks(topics.OBJECTS))
        self.create_subscription(String, topics.INTENT, self._on_intent, qos.LATCHED, callback_group=inputs,
                                 event_callbacks=self.lost.callbacks(topics.INTENT))
        self.create_timer(self.settings.status_period, self._status, callback_group=MutuallyExclusiveCallbackGroup())
        self.worker = LatestWorker(self._process, "compassnet_worker")
        state = "ready" if self.error is None else f"NOT READY ({self.error})"
        self.get_logger().info(f"{NODE_NAME} {state}: {topics.OBJECTS} + {topics.INTENT} -> {topics.AFFORDANCE}")

    def _load_model(self) -> AffordanceStage | None:
        import torch

        from compass_perception.model.predictor import default_checkpoint

        torch.set_num_threads(self.settings.torch_threads)
        path = self.settings.stage.checkpoint or str(default_checkpoint())
        try:
            stage = AffordanceStage(self.settings.stage)
        except (OSError, ValueError, RuntimeError, KeyError) as exc:
            self.error = (f"CompassNet checkpoint {path} could not be loaded ({exc}); "
                          "set parameter 'checkpoint' to a directory written by compass-train (and "
                          "'text_encoder_path' for one trained with a text encoder outside the packages)")
            self.get_logger().error(self.error)
            return None
        text = stage.predictor.config.text
        encoder = "all-MiniLM-L6-v2 (packaged)" if text.kind == "minilm" and not text.path else text.path
        self.get_logger().info(f"CompassNet loaded from {path} on {self.settings.stage.device} "
                               f"(text encoder {encoder}; abstain below {stage.threshold:.2f})")
        return stage

    def _on_objects(self, msg: ObjectCloudArray) -> None:
        self.counts["objects"] += 1
        self._objects = msg
        self._wake()

    def _on_intent(self, msg: String) -> None:
        text, refused = check_intent(msg.data, self.settings.max_intent_chars)
        if refused:
            self.counts["refused_intents"] += 1
            self.get_logger().warning(
                f"intent refused: {refused} ({printable(text, 60)!r}); "
                + (f"keeping the previous intent '{printable(self._intent)}'" if self._intent
                   else "waiting for an intent"))
            return
        self.counts["intents"] += 1
        self._intent = text
        self.get_logger().info(f"intent: '{printable(text)}'")
        self._wake()

    def _wake(self) -> None:
        if self._objects is not None and self._intent is not None:
            self.worker.submit((self._objects, self._intent))

    def _process(self, item: tuple[ObjectCloudArray, str]) -> None:
        objects, intent = item
        if self.stage is None:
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
        inputs = [ObjectInput(o.instance_id, o.label, msg_to_cloud(o.cloud)["xyz"]) for o in objects.objects]
        has_scene = objects.scene.width * objects.scene.height > 0
        scene = msg_to_cloud(objects.scene)["xyz"] if has_scene else None
        res = self.stage.run(inputs, intent, scene)
        self.counts["dropped_points"] += res.dropped_points
        for reason in res.ignored:
            self.get_logger().warning(f"{reason}; ignored")
        header = objects.header
        if not res.instance_ids:
            self.get_logger().info(f"no usable object in the frame; abstaining for '{printable(intent)}'")
        else:
            self.get_logger().info(
                f"'{printable(intent)}': target {res.target_instance} ({res.target_label or 'abstain'}), "
                f"max affordance {res.max_affordance:.2f} (threshold {res.threshold:.2f}), "
                f"{len(res.instance_ids)} objects, {len(res.points)} points, {res.infer_ms:.0f} ms")
        if self.cloud_pub.get_subscription_count() and len(res.points):
            self.cloud_pub.publish(cloud_to_msg(header, res.points, {"affordance": res.affordance},
                                                rgb=heat_colors(res.affordance)))
        return affordance_message(header, intent, res, objects.scene)

    def _status(self) -> None:
        if self.error is not None:
            self.get_logger().error(f"CompassNet is not running: {self.error}")
        snapshot = (*self.counts.values(), self.worker.superseded, self.lost.total)
        if snapshot != self._last_status:
            self._last_status = snapshot
            c = self.counts
            self.get_logger().info(
                f"inputs: objects {c['objects']}, intents {c['intents']} (refused {c['refused_intents']}); "
                f"results {c['results']} (abstained {c['abstained']}), dropped {self.worker.superseded}, "
                f"failed {c['failed']}, non-finite points dropped {c['dropped_points']}, lost {self.lost.total}")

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
    spin(CompassNetNode)


if __name__ == "__main__":
    main()
