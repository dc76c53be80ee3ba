"""Replay: rendered RGB-D bags played with compass-bag into compass-stack (its own process).

Checked for every frame the stack answers, whatever the model decides: every intent of the recording
gets grasp results; the header (frame, image stamp) is kept end to end; an OK result has its pose on
/grasp_pose and its grasp's contacts on the object CompassNet chose, which is a real object of the
scene (within 15 mm of its ground-truth surface); NO_TARGET means CompassNet abstained and no pose was
published for that frame. How often the decision matches the recording's ground truth (right object,
abstention for the negative intent) is measured and printed: it depends on the checkpoint's quality
(see BENCHMARKS.md), so it is reported rather than asserted here. Latency image -> result is printed.
"""

import json
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from compass_bringup.ros.demo import grasp_object
from compass_perception.ros.conversions import msg_to_cloud
from compass_perception.ros.qos import RESULTS, SENSOR
from geometry_msgs.msg import PoseStamped
from sensor_msgs.msg import Image

from compass_msgs.msg import AffordanceCloud, GraspResult
from compass_perception import topics

pytestmark = [pytest.mark.ros, pytest.mark.slow]
BIN = Path(sys.executable).parent


def _stamp(msg) -> int:
    return msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec


def _contact_distance(result: GraspResult, points: np.ndarray) -> float:
    """Distance (m) from the nearer of the grasp's two contacts to `points`."""
    from compass_grasp.grasp_set import quaternion_to_rotation

    p, q = result.grasp.pose.position, result.grasp.pose.orientation
    rot = quaternion_to_rotation(np.array([[q.x, q.y, q.z, q.w]]))[0]
    contacts = np.array([p.x, p.y, p.z]) + np.outer([-0.5, 0.5], rot[:, 1] * result.grasp.width)
    return min(float(np.linalg.norm(points - c, axis=1).min()) for c in contacts)


@pytest.mark.parametrize(("seed", "mode"), [(0, "one process"), (2, "processes")])
def test_replay_through_the_stack(spawn, ros_client, tmp_path, seed, mode):
    """Every intent answered; OK grasps on the chosen, real object; NO_TARGET without a pose."""
    bag = tmp_path / "scene"
    render = spawn([str(BIN / "compass-render-scene"), "--out", str(bag), "--seed", str(seed),
                    "--frames-per-intent", "8"])
    assert render.proc.wait(120) == 0, render.log_text()
    truth = json.loads((bag / "ground_truth.json").read_text())
    gt = np.load(bag / "ground_truth.npz")
    period_ns = int(1e9 / truth["rate_hz"])
    recorded_stamps = set(range(truth["first_stamp_ns"], truth["last_stamp_ns"] + 1, period_ns))

    image_seen: dict[int, float] = {}
    results: list[tuple[float, GraspResult]] = []
    affordance: dict[tuple[int, str], AffordanceCloud] = {}
    poses: list[PoseStamped] = []
    ros_client.node.create_subscription(Image, topics.COLOR_IMAGE,
                                        lambda m: image_seen.setdefault(_stamp(m), time.monotonic()), SENSOR)
    ros_client.node.create_subscription(GraspResult, topics.GRASP_RESULT,
                                        lambda m: results.append((time.monotonic(), m)), RESULTS)
    ros_client.node.create_subscription(AffordanceCloud, topics.AFFORDANCE,
                                        lambda m: affordance.__setitem__((_stamp(m), m.intent), m), RESULTS)
    ros_client.node.create_subscription(PoseStamped, topics.GRASP_POSE, poses.append, RESULTS)

    stack = spawn([str(BIN / "compass-stack")] + (["--processes"] if mode == "processes" else []))
    for node in ("perception_node", "compassnet_node", "grasp_node"):
        stack.wait_for_log(f"{node} ready", timeout=120)
    player = spawn([str(BIN / "compass-bag"), "play", str(bag), "--rate", "0.5"])
    assert player.proc.wait(timeout=240) == 0, player.log_text()
    intents = [i["text"] for i in truth["intents"]]
    ros_client.wait_for(lambda: {m.intent for _, m in results} >= set(intents), 90,
                        what="a grasp result for every intent")
    assert stack.alive(), stack.log_text()

    # A frame can be answered for two intents (the intent changed while it was the latest): a pose is
    # published for every OK answer and for no other, so per stamp the counts agree.
    pose_by_stamp: dict[int, list[PoseStamped]] = {}
    for p in poses:
        pose_by_stamp.setdefault(_stamp(p), []).append(p)
    ok_per_stamp: dict[int, int] = {}
    for _, m in results:
        ok_per_stamp[_stamp(m)] = ok_per_stamp.get(_stamp(m), 0) + int(m.status == GraspResult.OK)
    assert {k: len(v) for k, v in pose_by_stamp.items()} == {k: n for k, n in ok_per_stamp.items() if n}
    correct = []
    for intent in truth["intents"]:
        answers = [m for _, m in results if m.intent == intent["text"]]
        for m in answers:
            assert m.header.frame_id == truth["frame_id"] and _stamp(m) in recorded_stamps
            cloud = affordance[(_stamp(m), m.intent)]
            if m.status == GraspResult.OK:
                assert m.has_grasp and m.target_instance == cloud.target_instance >= 0
                assert any(p.header.frame_id == truth["frame_id"] and p.pose == m.grasp.pose
                           for p in pose_by_stamp[_stamp(m)])
                xyz = msg_to_cloud(cloud.cloud)
                chosen = xyz["xyz"][xyz["instance"] == m.target_instance]
                assert _contact_distance(m, chosen) < 0.015, "grasp is not on the object CompassNet chose"
                _, dist = grasp_object(m, gt, len(truth["objects"]))
                assert dist < 0.015, f"grasp contacts {dist * 1000:.0f} mm from every real object"
            else:
                assert m.status in (GraspResult.NO_TARGET, GraspResult.NO_GRASP), m.reason
                assert not m.has_grasp
                if m.status == GraspResult.NO_TARGET:
                    assert cloud.target_instance == -1
        last = answers[-1]
        if intent["target_instance"] < 0:
            correct.append(last.status == GraspResult.NO_TARGET)
        else:
            correct.append(last.status == GraspResult.OK
                           and grasp_object(last, gt, len(truth["objects"]))[0] == intent["target_instance"])

    latencies = [(t - image_seen[_stamp(m)]) * 1e3 for t, m in results if _stamp(m) in image_seen]
    print(f"\nreplay seed {seed}, {mode} ({truth['composition']['pair']}): {len(results)} results, "
          f"{sum(correct)}/{len(correct)} decisions match the ground truth; image -> grasp result latency "
          f"p50 {np.percentile(latencies, 50):.0f} ms, max {max(latencies):.0f} ms (replay at 0.5x)")
