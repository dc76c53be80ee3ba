"""Replay: a rendered RGB-D bag played into compass-stack (own process) must yield the right grasps.

Positive intents: the grasp's contacts lie on the ground-truth target object. The negative intent:
NO_TARGET and nothing on /grasp_pose for those frames. Latency from image to grasp result is printed.
Uses the shipped CompassNet checkpoint, the geometric segmenter and the sensor depth of the bag.
"""

import json
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from geometry_msgs.msg import PoseStamped
from sensor_msgs.msg import Image

from compass_msgs.msg import GraspResult
from compass_perception import topics
from compass_bringup.ros.demo import grasp_object
from compass_perception.ros.qos import RESULTS, SENSOR

pytestmark = [pytest.mark.ros, pytest.mark.slow]
BIN = Path(sys.executable).parent


def _stamp(msg) -> int:
    return msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec


@pytest.mark.parametrize("seed", [0, 2])
def test_replay_grasps_land_on_targets(spawn, ros_client, tmp_path, seed):
    """Every intent of the recording is answered; positives on the target object, the negative abstains."""
    bag = tmp_path / "scene"
    spawn([str(BIN / "compass-render-scene"), "--out", str(bag), "--seed", str(seed),
           "--frames-per-intent", "8"]).proc.wait(120)
    truth = json.loads((bag / "ground_truth.json").read_text())
    gt = np.load(bag / "ground_truth.npz")

    image_seen: dict[int, float] = {}
    results: list[tuple[float, GraspResult]] = []
    poses: list[PoseStamped] = []
    ros_client.node.create_subscription(Image, topics.COLOR_IMAGE,
                                        lambda m: image_seen.setdefault(_stamp(m), time.monotonic()), SENSOR)
    ros_client.node.create_subscription(GraspResult, topics.GRASP_RESULT,
                                        lambda m: results.append((time.monotonic(), m)), RESULTS)
    ros_client.node.create_subscription(PoseStamped, topics.GRASP_POSE, poses.append, RESULTS)

    stack = spawn([str(BIN / "compass-stack")])
    stack.wait_for_log("compass stack running", timeout=120)
    player = spawn([str(BIN / "compass-bag"), "play", str(bag), "--rate", "0.5"])
    player.proc.wait(timeout=240)
    assert player.proc.returncode == 0, player.log_text()
    intents = [i["text"] for i in truth["intents"]]
    ros_client.wait_for(lambda: {m.intent for _, m in results} >= set(intents), 90,
                        what="a grasp result for every intent")

    latencies = [(t - image_seen[_stamp(m)]) * 1e3 for t, m in results if _stamp(m) in image_seen]
    print(f"\nseed {seed}: {len(results)} results; image -> grasp result latency p50 "
          f"{np.percentile(latencies, 50):.0f} ms, max {max(latencies):.0f} ms (replay at 0.5x)")
    pose_stamps = {_stamp(p) for p in poses}
    for intent in truth["intents"]:
        answers = [m for _, m in results if m.intent == intent["text"]]
        last = answers[-1]
        if intent["target_instance"] < 0:
            assert all(m.status == GraspResult.NO_TARGET for m in answers), [m.reason for m in answers]
            assert not pose_stamps & {_stamp(m) for m in answers}, "a pose was published for a negative intent"
        else:
            assert last.status == GraspResult.OK and last.has_grasp, last.reason
            k, dist = grasp_object(last, gt, len(truth["objects"]))
            target = truth["objects"][intent["target_instance"]]["category"]
            assert k == intent["target_instance"], (
                f"{intent['text']!r}: grasp on {truth['objects'][k]['category']}, expected {target}")
            assert dist < 0.015, f"grasp contacts {dist * 1000:.0f} mm from the target's surface"
            assert _stamp(last) in pose_stamps and last.header.frame_id == truth["frame_id"]
