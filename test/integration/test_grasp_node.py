"""grasp_node in its own process: plans on an AffordanceCloud, keeps the header, answers the service."""

from __future__ import annotations

import re
import subprocess
import sys

import numpy as np
import pytest
from compass_common.ros.conversions import cloud_to_msg
from compass_common.ros.qos import LATCHED, RESULTS
from compass_grasp.config import config_from_flat
from compass_grasp.grasp_set import quaternion_to_rotation
from compass_grasp.planner import plan_grasps
from compass_grasp.synthetic import four_object_scene
from geometry_msgs.msg import PoseStamped
from std_msgs.msg import Header, String
from visualization_msgs.msg import Marker, MarkerArray

from compass_common import topics
from compass_msgs.msg import AffordanceCloud, GraspCandidateArray, GraspResult
from compass_msgs.srv import GetGrasp

pytestmark = pytest.mark.ros
FRAME_ID = "camera_color_optical_frame"
# The camera frame seen from base_link: half turn about z, then 10 cm along x and 50 cm up.
TRANSFORM = [0.1, 0.0, 0.5, 0.0, 0.0, 1.0, 0.0]
NODE = [
    sys.executable,
    "-m",
    "compass_grasp.ros.grasp_node",
    "--ros-args",
    "--params-file",
    "config/grasp_node.yaml",
    "-p",
    "output_frame:=base_link",
    "-p",
    f"output_from_input:=[{', '.join(map(str, TRANSFORM))}]",
    "-p",
    "status_period:=0.5",
]


@pytest.fixture(scope="module")
def scene():
    return four_object_scene(2048, seed=5)


def header(sec: int) -> Header:
    h = Header(frame_id=FRAME_ID)
    h.stamp.sec, h.stamp.nanosec = sec, 123_000_000
    return h


def affordance_msg(scene, sec, intent, affordance, target, fields=True) -> AffordanceCloud:
    h = header(sec)
    extra = {"affordance": affordance.astype(np.float32), "instance": scene.instance.astype(np.int32)}
    return AffordanceCloud(
        header=h,
        intent=intent,
        cloud=cloud_to_msg(h, scene.points, fields=extra if fields else {"affordance": extra["affordance"]}),
        instance_ids=[0, 1, 2, 3],
        instance_scores=[0.9, 0.1, 0.1, 0.1],
        instance_labels=["mug", "box", "can", "knife"],
        target_instance=target,
        max_affordance=float(affordance.max()),
        scene=cloud_to_msg(h, scene.scene_points),
    )


def test_help_works_without_ros():
    """--help prints the topics and parameters and exits 0."""
    out = subprocess.run(
        [sys.executable, "-m", "compass_grasp.ros.grasp_node", "--help"], capture_output=True, text=True, timeout=60
    )
    assert out.returncode == 0 and "/compass/affordance" in out.stdout and "gripper.max_width" in out.stdout


def test_node_end_to_end(spawn, ros_client, scene):
    """OK with the handle grasp (transformed, stamp kept), NO_TARGET without a pose, ERROR on a bad cloud, service."""
    node = spawn(NODE)
    node.wait_for_log("grasp_node ready", timeout=60)
    results = ros_client.subscribe(GraspResult, topics.GRASP_RESULT, RESULTS)
    candidates = ros_client.subscribe(GraspCandidateArray, topics.GRASP_CANDIDATES, RESULTS)
    poses = ros_client.subscribe(PoseStamped, topics.GRASP_POSE, RESULTS)
    markers = ros_client.subscribe(MarkerArray, topics.GRASP_MARKERS, RESULTS)
    pub = ros_client.publisher(AffordanceCloud, topics.AFFORDANCE, RESULTS)
    ros_client.wait_for_subscribers(pub, timeout=30)
    ros_client.wait_for_publishers(topics.GRASP_RESULT, timeout=30)

    mug = scene.objects[0]
    affordance = np.zeros(len(scene.points))
    affordance[: len(mug.points)] = np.where(mug.part_mask("handle"), 1.0, 0.05)
    pub.publish(affordance_msg(scene, 100, "pick up the mug by its handle", affordance, 0))
    ros_client.wait_for(
        lambda: len(results) >= 1 and len(poses) >= 1 and len(candidates) >= 1 and len(markers) >= 1,
        timeout=60,
        what="first grasp outputs",
    )
    res = results[0]
    assert res.status == GraspResult.OK, res.reason
    assert res.header.frame_id == "base_link" and (res.header.stamp.sec, res.header.stamp.nanosec) == (100, 123_000_000)
    assert res.intent == "pick up the mug by its handle" and res.target_label == "mug" and res.has_grasp
    cands = candidates[0].candidates
    assert len(cands) >= 1 and all(a.score >= b.score for a, b in zip(cands, cands[1:], strict=False))
    assert candidates[0].header == res.header and poses[0].header == res.header
    assert poses[0].pose == res.grasp.pose
    assert markers[0].markers[0].action == Marker.DELETEALL and len(markers[0].markers) == 1 + 3 * min(5, len(cands))

    # Same config and seed in this process: the node's best grasp, moved by the static transform.
    config = config_from_flat({})
    local = plan_grasps(scene.points, affordance, scene.instance, 0, scene.scene_points, config)
    rot = quaternion_to_rotation(np.array([TRANSFORM[3:]]))[0]
    want = rot @ local.grasps.translations[0] + np.array(TRANSFORM[:3])
    p = res.grasp.pose.position
    np.testing.assert_allclose([p.x, p.y, p.z], want, atol=1e-5)
    assert res.grasp.affordance > 0.9  # the handle

    # Abstention: NO_TARGET, no pose; then a cloud without an instance field: ERROR, node alive.
    # The node plans only the latest cloud (older ones are dropped): send one at a time.
    empty = AffordanceCloud(header=header(103), intent="nothing there", target_instance=0)
    empty.cloud = cloud_to_msg(empty.header, np.zeros((0, 3), np.float32))
    for k, msg in enumerate(
        [
            affordance_msg(scene, 101, "play music", np.zeros(len(scene.points)), -1),
            affordance_msg(scene, 102, "broken", affordance, 0, fields=False),
            empty,
        ]
    ):
        pub.publish(msg)
        ros_client.wait_for(lambda k=k: len(results) >= k + 2, timeout=60, what=f"result {k + 2}")
    by_stamp = {r.header.stamp.sec: r for r in results}
    assert by_stamp[101].status == GraspResult.NO_TARGET and "abstained" in by_stamp[101].reason
    assert not by_stamp[101].has_grasp and by_stamp[101].target_instance == -1
    assert by_stamp[102].status == GraspResult.ERROR and "no 'instance' field" in by_stamp[102].reason
    assert by_stamp[103].status == GraspResult.NO_TARGET and "empty" in by_stamp[103].reason
    assert len(poses) == 1 and node.alive()

    # Service: a known intent without a new cloud and an unknown intent both time out with ERROR.
    client = ros_client.node.create_client(GetGrasp, topics.GET_GRASP_SERVICE)
    assert client.wait_for_service(timeout_sec=30)

    def call(intent, timeout_s):
        future = client.call_async(GetGrasp.Request(intent=intent, timeout_s=timeout_s))
        ros_client.wait_for(future.done, timeout=30, what=f"GetGrasp({intent!r})")
        return future.result().result

    intents = ros_client.subscribe(String, topics.INTENT, LATCHED)
    # No new cloud within the timeout: ERROR saying so, never the older result as if it were new.
    got = call("pick up the mug by its handle", 1.0)
    assert got.status == GraspResult.ERROR and "is not returned as new" in got.reason
    missing = call("cut paper", 0.3)
    assert missing.status == GraspResult.ERROR and "no cloud for intent 'cut paper'" in missing.reason
    # A request for another intent than the current one publishes it, so the service alone drives the stack.
    ros_client.wait_for(lambda: intents and intents[-1].data == "cut paper", timeout=30, what="/intent 'cut paper'")
    # A request waits for a result newer than itself: it gets the cloud published while it waits.
    future = client.call_async(GetGrasp.Request(intent="pick up the mug by its handle", timeout_s=30.0))
    ros_client.wait_for(
        lambda: node.log_text().count("GetGrasp 'pick up the mug by its handle': waiting") == 2,
        timeout=30,
        what="the node waiting in GetGrasp",
    )
    pub.publish(affordance_msg(scene, 150, "pick up the mug by its handle", affordance, 0))
    ros_client.wait_for(future.done, timeout=25, what="GetGrasp answered with the new cloud")
    assert future.result().result.header.stamp.sec == 150
    ros_client.wait_for(lambda: len(results) >= 5, timeout=30, what="the stamp-150 result")
    ros_client.wait_for(
        lambda: "dropped 0; results: ok 2, no_target 2, no_grasp 0, error 1" in node.log_text(),
        timeout=30,
        what="status line with the counts",
    )

    # A burst faster than planning: the node keeps only the latest cloud and counts the others as dropped.
    n_before = len(results)
    for sec in range(200, 206):
        pub.publish(affordance_msg(scene, sec, "pick up the mug by its handle", affordance, 0))
    ros_client.wait_for(
        lambda: any(r.header.stamp.sec == 205 for r in results[n_before:]), timeout=60, what="the burst's last cloud"
    )

    def dropped() -> int:
        counts = re.findall(r"clouds: received \d+, processed \d+, dropped (\d+)", node.log_text())
        return int(counts[-1]) if counts else 0

    planned = len(results) - n_before
    ros_client.wait_for(lambda: dropped() == 6 - planned, timeout=30, what=f"status line: dropped {6 - planned}")
    assert planned < 6


def test_node_without_its_backend_stays_up_and_answers_error(spawn, ros_client, scene):
    """Backend anygrasp without the licensed SDK: configure fails; the node stays up, unconfigured.

    It says why every status period and answers GetGrasp ERROR with its state and the reason.
    """
    node = spawn([sys.executable, "-m", "compass_grasp.ros.grasp_node", "--ros-args", "-p", "backend:=anygrasp",
                  "-p", "status_period:=0.3"])
    node.wait_for_log("NOT READY", timeout=60)
    assert "checkpoint not found" in node.log_text() and "licensed" in node.log_text()
    assert ros_client.lifecycle_state("grasp_node") == "unconfigured"
    response = ros_client.call(GetGrasp, topics.GET_GRASP_SERVICE, GetGrasp.Request(intent="pick up the mug"))
    assert response.result.status == GraspResult.ERROR
    assert "unconfigured" in response.result.reason and "could not be built" in response.result.reason
    ros_client.wait_for(lambda: node.log_text().count("grasp planning is not running") >= 2, timeout=20,
                        what="the reason repeated every status period")
    assert node.alive() and "Traceback" not in node.log_text()
