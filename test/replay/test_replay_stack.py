"""Replay: rendered RGB-D bags played with compass-bag into compass-stack (its own process).

Checked for every frame the stack answers, whatever the model decides: every intent of the recording
gets grasp results; the header (frame, image stamp) is kept end to end; an OK result has its pose on
/grasp_pose and its contacts on the object CompassNet chose, a real object of the scene (within 25 mm
of its ground-truth surface, hidden faces included); NO_TARGET means CompassNet abstained and no pose
was published for that frame. How often the decision matches the recording's ground truth (right object,
abstention for the negative intent) is measured and printed: it depends on the checkpoint's quality
(see BENCHMARKS.md and docs/stack.md, where the stack is wrong on some scenes), so on seeds 0 and 2 it is
reported; on seed 3 (the demo's scene) the shipped checkpoint must get all three decisions right, which
guards the whole chain (camera -> objects -> gravity alignment -> CompassNet -> grasp) against a
regression that the contract checks alone would miss. Latency image -> result is printed.
"""

import json
import sys
import time
from collections import Counter
from pathlib import Path

import numpy as np
import pytest
from compass_bringup.ros.demo import grasp_object
from compass_common.ros.conversions import msg_to_cloud
from compass_common.ros.qos import RESULTS, SENSOR
from geometry_msgs.msg import PoseStamped
from sensor_msgs.msg import Image

from compass_common import topics
from compass_msgs.msg import AffordanceCloud, GraspResult

pytestmark = [pytest.mark.ros, pytest.mark.slow]
BIN = Path(sys.executable).parent


def _stamp(msg) -> int:
    return msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec


# The nearer contact of an OK grasp must lie this close to the true surface of its object. Grasps from
# one view may hold faces the camera did not see (the grasp stage completes the cloud down to the table,
# GraspConfig.complete_to_plane); those walls follow the footprint, not a curved surface, and were
# measured up to about 2 cm off it (a vase on seed 3), so the tolerance is 25 mm: objects stand
# decimetres apart, and a grasp in the air or on another object is far outside it.
SURFACE_TOLERANCE = 0.025


def _gt_object_of(points: np.ndarray, gt, n_objects: int) -> int:
    """The ground-truth object most of a perceived cloud's points are nearest to (its visible points)."""
    from scipy.spatial import cKDTree

    dists = np.stack([cKDTree(gt[f"object_{k}"]).query(points)[0] if len(gt[f"object_{k}"])
                      else np.full(len(points), np.inf) for k in range(n_objects)])
    return int(np.bincount(dists.argmin(0), minlength=n_objects).argmax())


def _chosen_gt_object(cloud: AffordanceCloud, gt, n_objects: int) -> int:
    """The ground-truth object of the instance CompassNet chose in an affordance cloud (-1: abstained)."""
    if cloud.target_instance < 0:
        return -1
    xyz = msg_to_cloud(cloud.cloud)
    return _gt_object_of(xyz["xyz"][xyz["instance"] == cloud.target_instance], gt, n_objects)


@pytest.mark.parametrize(("seed", "mode", "must_agree"),
                         [(0, "one process", False), (2, "processes", False), (3, "processes", True)])
def test_replay_through_the_stack(spawn, ros_client, tmp_path, seed, mode, must_agree):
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
    # published for every OK answer and for no other, so per stamp the counts agree. Results and poses
    # arrive on two topics in the executor's thread while the stack still answers the last frames, so
    # the check runs on a snapshot of both taken when they agree and every answer's affordance cloud is
    # in (a result whose pose is still on its way would otherwise read as a missing pose).
    snapshot: dict[str, list] = {}

    def poses_match_ok_answers() -> bool:
        res, ps = list(results), list(poses)
        ok = Counter(_stamp(m) for _, m in res if m.status == GraspResult.OK)
        if ok != Counter(_stamp(p) for p in ps) or any((_stamp(m), m.intent) not in affordance for _, m in res):
            return False
        snapshot.update(results=res, poses=ps)
        return True

    ros_client.wait_for(poses_match_ok_answers, 60, what="a grasp pose for every OK result and for no other")
    answered, published = snapshot["results"], snapshot["poses"]
    pose_by_stamp: dict[int, list[PoseStamped]] = {}
    for p in published:
        pose_by_stamp.setdefault(_stamp(p), []).append(p)
    correct = []
    for intent in truth["intents"]:
        answers = [m for _, m in answered if m.intent == intent["text"]]
        for m in answers:
            assert m.header.frame_id == truth["frame_id"] and _stamp(m) in recorded_stamps
            cloud = affordance[(_stamp(m), m.intent)]
            if m.status == GraspResult.OK:
                assert m.has_grasp and m.target_instance == cloud.target_instance >= 0
                assert any(p.header.frame_id == truth["frame_id"] and p.pose == m.grasp.pose
                           for p in pose_by_stamp[_stamp(m)])
                chosen = _chosen_gt_object(cloud, gt, len(truth["objects"]))
                on, dist = grasp_object(m, gt, len(truth["objects"]))
                assert on == chosen, f"grasp on object {on}, CompassNet chose object {chosen} ({m.reason!r})"
                assert dist < SURFACE_TOLERANCE, f"grasp contacts {dist * 1000:.0f} mm from the object's surface"
            else:
                assert m.status in (GraspResult.NO_TARGET, GraspResult.NO_GRASP), m.reason
                assert not m.has_grasp
                if m.status == GraspResult.NO_TARGET:
                    assert cloud.target_instance == -1
        # The decision is the last answer's: abstain, or the object chosen. A positive also needs a pose on
        # that object: the last answer's, or (when the grasp stage found no collision-free grasp on that
        # frame, NO_GRASP) an earlier frame's on the same object.
        last = answers[-1]
        if intent["target_instance"] < 0:
            correct.append(last.status == GraspResult.NO_TARGET)
        else:
            chosen = _chosen_gt_object(affordance[(_stamp(last), last.intent)], gt, len(truth["objects"]))
            posed = [m for m in answers if m.status == GraspResult.OK]
            pose = last if last.status == GraspResult.OK else (posed[-1] if posed else None)
            correct.append(chosen == intent["target_instance"] and pose is not None
                           and grasp_object(pose, gt, len(truth["objects"]))[0] == chosen)

    latencies = [(t - image_seen[_stamp(m)]) * 1e3 for t, m in answered if _stamp(m) in image_seen]
    print(f"\nreplay seed {seed}, {mode} ({truth['composition']['pair']}): {len(answered)} results, "
          f"{sum(correct)}/{len(correct)} decisions match the ground truth; image -> grasp result latency "
          f"p50 {np.percentile(latencies, 50):.0f} ms, max {max(latencies):.0f} ms (replay at 0.5x)")
    if must_agree:
        assert all(correct), f"decisions against ground truth on the demo's scene: {correct}"
