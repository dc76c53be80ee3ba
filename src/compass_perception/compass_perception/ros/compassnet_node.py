"""compassnet_node: per-object clouds + an intent -> per-point affordance, per-instance scores, a target or abstention.

Subscriptions: /compass/objects (compass_msgs/ObjectCloudArray, reliable) and /intent (std_msgs/String,
transient local, so a node started late still gets the last intent). An empty or whitespace intent, or
one longer than ``max_intent_chars``, is refused with a log line and the previous intent stays in force;
intents are logged with control and bidi characters escaped. Messages the middleware lost on either
input are counted and logged.
Publications (reliable, depth 10): /compass/affordance (compass_msgs/AffordanceCloud: camera-frame points
with fields affordance and instance, instance ids/scores/labels, target instance or -1, the scene cloud
passed through) and /compass/affordance_cloud (sensor_msgs/PointCloud2 coloured by affordance, for RViz).

A lifecycle node (compass_common.ros.node): the model loads on configure and is freed on cleanup (a
missing or broken checkpoint fails the configure transition with the path in the log; the node stays up,
unconfigured); only an active node publishes. While inactive, objects are counted as ignored and an
intent is kept for activation. A plain start configures and activates (parameter ``autostart``). Inference
runs on a worker thread on the latest objects and intent whenever either changes; inputs superseded
before the worker got to them are counted as dropped and reported every status_period seconds.
Clouds are gravity-aligned before inference (compass_perception.gravity): the model is trained on
z-up table scenes.

Parameters (read-only, defaults in config/compassnet_node.yaml): see PARAMETERS below.
"""

from __future__ import annotations

import traceback
from dataclasses import dataclass

import numpy as np
from compass_common.ros import qos
from compass_common.ros.conversions import ConversionError, cloud_to_msg, msg_to_cloud
from compass_common.ros.guards import check_intent, printable
from compass_common.ros.node import CompassNode, ConfigureError, node_main
from compass_common.ros.params import Specs, check_values
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from sensor_msgs.msg import PointCloud2
from std_msgs.msg import String

from compass_common import topics
from compass_msgs.msg import AffordanceCloud, ObjectCloudArray
from compass_perception.affordance import AffordanceConfig, AffordanceResult, AffordanceStage, ObjectInput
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


class CompassNetNode(CompassNode):
    """The CompassNet node (see the module docstring for topics and parameters)."""

    NAME = NODE_NAME
    NOT_RUNNING = "CompassNet is not running"

    def __init__(self) -> None:
        super().__init__(DEFAULTS, PARAMETERS, validate_parameters)
        self.stage: AffordanceStage | None = None
        self.counts = {"objects": 0, "intents": 0, "refused_intents": 0, "results": 0, "abstained": 0,
                       "failed": 0, "dropped_points": 0}
        self._objects: ObjectCloudArray | None = None
        self._intent: str | None = None

    def load(self) -> None:
        """Load the CompassNet checkpoint (ConfigureError names the path and the parameters to set)."""
        import torch

        from compass_perception.model.predictor import default_checkpoint

        torch.set_num_threads(self.settings.torch_threads)
        path = self.settings.stage.checkpoint or str(default_checkpoint())
        try:
            stage = AffordanceStage(self.settings.stage)
        except (OSError, ValueError, RuntimeError, KeyError) as exc:
            raise ConfigureError(f"CompassNet checkpoint {path} could not be loaded ({exc}); "
                                 "set parameter 'checkpoint' to a directory written by compass-train (and "
                                 "'text_encoder_path' for one trained with a text encoder outside the packages)"
                                 ) from exc
        text = stage.predictor.config.text
        encoder = "all-MiniLM-L6-v2 (packaged)" if text.kind == "minilm" and not text.path else text.path
        self.get_logger().info(f"CompassNet loaded from {path} on {self.settings.stage.device} "
                               f"(text encoder {encoder}; abstain below {stage.threshold:.2f})")
        self.stage = stage

    def release(self) -> None:
        """Drop the model and the inputs held for it."""
        self.stage = None
        self._objects = None

    def create_interfaces(self) -> None:
        """Publishers of the affordance outputs; the objects and intent subscriptions."""
        self.affordance_pub = self.publisher(AffordanceCloud, topics.AFFORDANCE, qos.RESULTS)
        self.cloud_pub = self.publisher(PointCloud2, topics.AFFORDANCE_CLOUD, qos.RESULTS)
        # Both inputs only store the latest message and wake the worker; they share one group so the
        # (objects, intent) pair handed to the worker is consistent. Inference runs on the worker thread.
        inputs = MutuallyExclusiveCallbackGroup()
        self.subscription(ObjectCloudArray, topics.OBJECTS, self._on_objects, qos.RESULTS,
                          callback_group=inputs, event_callbacks=self.lost.callbacks(topics.OBJECTS))
        self.subscription(String, topics.INTENT, self._on_intent, qos.LATCHED, callback_group=inputs,
                          event_callbacks=self.lost.callbacks(topics.INTENT))

    def on_deactivate(self, state):
        """Forget the objects: after activation only objects received while active are used."""
        self._objects = None
        return super().on_deactivate(state)

    def ready_line(self) -> str:
        """Inputs and output."""
        return f"{topics.OBJECTS} + {topics.INTENT} -> {topics.AFFORDANCE}"

    def _on_objects(self, msg: ObjectCloudArray) -> None:
        if not self.accepting("objects"):
            return
        self.counts["objects"] += 1
        self._objects = msg
        self._wake()

    def _on_intent(self, msg: String) -> None:
        # The intent is state, not work: one that arrives while inactive is kept (latched topic) and used
        # from activation on; nothing runs until then.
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
        waiting = "" if self.active else f" (kept; {NODE_NAME} is {self.state_label}, nothing runs until active)"
        self.get_logger().info(f"intent: '{printable(text)}'{waiting}")
        if self.active:
            self._wake()

    def _wake(self) -> None:
        if self._objects is not None and self._intent is not None and self.worker is not None:
            self.worker.submit((self._objects, self._intent))

    def process(self, item: tuple[ObjectCloudArray, str]) -> None:
        """Run CompassNet on one (objects, intent) pair and publish the AffordanceCloud."""
        objects, intent = item
        stage = self.stage
        if stage is None:
            return
        try:
            msg = self._infer(stage, objects, intent)
        except (ValueError, ConversionError) as exc:
            self.counts["failed"] += 1
            self.get_logger().warning(f"frame at {objects.header.stamp.sec}.{objects.header.stamp.nanosec:09d} "
                                      f"skipped: {exc}")
            return
        except Exception as exc:  # noqa: BLE001 - one bad frame must not stop the node
            self.counts["failed"] += 1
            self.get_logger().error(f"inference failed: {exc}\n{traceback.format_exc()}")
            return
        if not self.may_publish("affordance"):
            return
        self.affordance_pub.publish(msg)
        self.counts["results"] += 1
        self.counts["abstained"] += int(msg.target_instance < 0)

    def _infer(self, stage: AffordanceStage, objects: ObjectCloudArray, intent: str) -> AffordanceCloud:
        inputs = [ObjectInput(o.instance_id, o.label, msg_to_cloud(o.cloud)["xyz"]) for o in objects.objects]
        has_scene = objects.scene.width * objects.scene.height > 0
        scene = msg_to_cloud(objects.scene)["xyz"] if has_scene else None
        res = stage.run(inputs, intent, scene)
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
        if self.active and self.cloud_pub.get_subscription_count() and len(res.points):
            self.cloud_pub.publish(cloud_to_msg(header, res.points, {"affordance": res.affordance},
                                                rgb=heat_colors(res.affordance)))
        return affordance_message(header, intent, res, objects.scene)

    def status_line(self) -> str:
        """Input, result and drop counts."""
        c = self.counts
        return (f"inputs: objects {c['objects']}, intents {c['intents']} (refused {c['refused_intents']}); "
                f"results {c['results']} (abstained {c['abstained']}), dropped {self.superseded}, "
                f"failed {c['failed']}, non-finite points dropped {c['dropped_points']}, lost {self.lost.total}")


def main(args: list[str] | None = None) -> None:
    """Run the node (ros2 run compass_perception compassnet_node [--ros-args ...])."""
    node_main(CompassNetNode, args, f"CompassNet node: {topics.OBJECTS} + {topics.INTENT} -> {topics.AFFORDANCE}.",
              DEFAULTS, PARAMETERS, "config/compassnet_node.yaml")


if __name__ == "__main__":
    main()
