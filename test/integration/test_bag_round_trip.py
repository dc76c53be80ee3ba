"""compass-bag across processes: record compass_msgs from this process, play them back, compare decoded."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from compass_common.ros.conversions import cloud_to_msg
from compass_common.ros.qos import LATCHED, RESULTS
from rclpy.serialization import deserialize_message, serialize_message
from ros_harness import bound_sockets, outside_loopback
from std_msgs.msg import Header, String

from compass_msgs.msg import GraspCandidate, GraspResult, ObjectCloud, ObjectCloudArray

pytestmark = pytest.mark.ros
BAG_CMD = [str(Path(sys.executable).parent / "compass-bag")]


def _objects(i: int) -> ObjectCloudArray:
    header = Header(frame_id="camera_color_optical_frame")
    header.stamp.sec, header.stamp.nanosec = 100 + i, 5000 * i
    rng = np.random.default_rng(i)
    obj = ObjectCloud(header=header, instance_id=i, label="object", score=0.9, bbox=[1, 2, 30, 40], n_mask_pixels=77)
    obj.cloud = cloud_to_msg(header, rng.random((50, 3)), rgb=rng.integers(0, 255, (50, 3)).astype(np.uint8))
    return ObjectCloudArray(header=header, objects=[obj], scene=cloud_to_msg(header, rng.random((20, 3))))


def _result(i: int) -> GraspResult:
    grasp = GraspCandidate(object_id=i, score=0.5, grasp_score=0.8, affordance=0.625, width=0.04)
    grasp.pose.position.x, grasp.pose.orientation.w = 0.1 * i, 1.0
    return GraspResult(status=GraspResult.OK, reason="ok", intent=f"intent {i}", target_instance=i,
                       has_grasp=True, grasp=grasp)


def _canonical(msg):
    """The message as a subscriber decodes it (float32 fields rounded, arrays typed)."""
    return deserialize_message(serialize_message(msg), type(msg))


def test_record_play_round_trip(spawn, ros_client, tmp_path):
    """Messages recorded by `compass-bag record` come back equal from `compass-bag play`, QoS kept."""
    bag = tmp_path / "roundtrip"
    n = 4
    pub_objects = ros_client.publisher(ObjectCloudArray, "/rt/objects", RESULTS)
    pub_results = ros_client.publisher(GraspResult, "/rt/result", RESULTS)
    pub_intent = ros_client.publisher(String, "/rt/intent", LATCHED)
    recorder = spawn(BAG_CMD + ["record", str(bag), "--topics", "/rt/objects", "/rt/result", "/rt/intent",
                                "--max-messages", str(2 * n + 1)])
    for pub in (pub_objects, pub_results, pub_intent):
        ros_client.wait_for_subscribers(pub, timeout=30)
    sockets = bound_sockets(recorder.proc.pid)  # LOCALHOST: compass-bag applied the loopback profile
    assert sockets and not outside_loopback(sockets), f"compass-bag record binds {sockets}"
    sent_objects, sent_results = [_objects(i) for i in range(n)], [_result(i) for i in range(n)]
    pub_intent.publish(String(data="I need thin vegetable slices"))
    for a, b in zip(sent_objects, sent_results, strict=True):
        pub_objects.publish(a)
        pub_results.publish(b)
    recorder.proc.wait(timeout=30)
    assert recorder.proc.returncode == 0, recorder.log_text()

    info = json.loads(subprocess.run(BAG_CMD + ["info", str(bag), "--json"], capture_output=True, text=True,
                                     check=True).stdout)
    topics = {t["name"]: t for t in info["topics"]}
    assert info["storage"] == "mcap" and info["message_count"] == 2 * n + 1
    assert topics["/rt/objects"]["msgtype"] == "compass_msgs/msg/ObjectCloudArray"
    assert topics["/rt/intent"]["transient_local"] and not topics["/rt/objects"]["transient_local"]

    for pub in (pub_objects, pub_results, pub_intent):  # the played bag must be the only source now
        ros_client.node.destroy_publisher(pub)
    got_objects = ros_client.subscribe(ObjectCloudArray, "/rt/objects", RESULTS)
    got_results = ros_client.subscribe(GraspResult, "/rt/result", RESULTS)
    got_intent = ros_client.subscribe(String, "/rt/intent", LATCHED)
    player = spawn(BAG_CMD + ["play", str(bag), "--wait-timeout", "30"])
    # The intent is latched: the sample of this process's own (destroyed) publisher may still arrive
    # besides the played one, so at least one is expected, all with the recorded text.
    try:
        ros_client.wait_for(lambda: len(got_objects) >= n and len(got_results) >= n and len(got_intent) >= 1, 60,
                            what="all played messages")
    except TimeoutError as exc:
        raise AssertionError(f"received {len(got_objects)} objects, {len(got_results)} results, "
                             f"{len(got_intent)} intents; player:\n{player.log_text()}") from exc
    player.proc.wait(timeout=30)
    assert player.proc.returncode == 0, player.log_text()
    assert got_objects == [_canonical(m) for m in sent_objects]
    assert got_results == [_canonical(m) for m in sent_results]
    assert {m.data for m in got_intent} == {"I need thin vegetable slices"}
    for bad, message in ((["/rt/objects"], "takes TOPIC=N"), (["/nope=2"], "names topics not played")):
        res = subprocess.run(BAG_CMD + ["play", str(bag), "--min-subscribers", *bad], capture_output=True, text=True)
        assert res.returncode != 0 and message in res.stderr, res.stderr


def test_bag_cli_errors(tmp_path):
    """info/play of a folder that is not a bag exit with a clear message; --help works."""
    for sub in ("info", "play"):
        res = subprocess.run(BAG_CMD + [sub, str(tmp_path)], capture_output=True, text=True)
        assert res.returncode != 0 and "not a rosbag2 bag" in res.stderr
    assert "record" in subprocess.run(BAG_CMD + ["--help"], capture_output=True, text=True, check=True).stdout
