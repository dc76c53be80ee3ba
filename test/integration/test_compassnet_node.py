"""compassnet_node in its own process: late-joining intent, refused empty intents, bad clouds survived."""

import sys
from pathlib import Path

import numpy as np
import pytest
from compass_common.ros.conversions import cloud_to_msg, msg_to_cloud
from compass_common.ros.qos import LATCHED, RESULTS
from std_msgs.msg import Header, String

from compass_common import topics
from compass_msgs.msg import AffordanceCloud, ObjectCloud, ObjectCloudArray

pytestmark = pytest.mark.ros
NODE = str(Path(sys.executable).parent / "compassnet_node")
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "unit" / "model"))


@pytest.fixture(scope="module")
def tiny_checkpoint(tmp_path_factory) -> Path:
    """A tiny random CompassNet saved with save_pretrained (loaded by the node's production path)."""
    from compass_perception.model.modeling_compassnet import CompassNet
    from compassnet_helpers import make_tiny_bert, tiny_config

    root = tmp_path_factory.mktemp("tiny_compassnet")
    exp = tiny_config(make_tiny_bert(root / "text"))
    return CompassNet(exp.model).save_pretrained(root / "ckpt", exp)


def _frame(stamp_sec: int, with_bad: bool = False) -> ObjectCloudArray:
    header = Header(frame_id="camera_color_optical_frame")
    header.stamp.sec = stamp_sec
    rng = np.random.default_rng(stamp_sec)
    out = ObjectCloudArray(header=header)
    for i, centre in enumerate(([0.1, 0.0, 0.6], [-0.1, 0.0, 0.65])):
        pts = (rng.normal(scale=0.02, size=(200, 3)) + centre).astype(np.float32)
        if with_bad and i == 0:
            pts[:20] = np.nan
        out.objects.append(ObjectCloud(header=header, instance_id=3 + i, label="object", score=1.0,
                                       cloud=cloud_to_msg(header, pts)))
    if with_bad:  # an object with no points at all
        out.objects.append(ObjectCloud(header=header, instance_id=9, cloud=cloud_to_msg(header, np.zeros((0, 3)))))
    table = np.c_[rng.uniform(-0.3, 0.3, (800, 2)), np.full(800, 0.7)].astype(np.float32)
    out.scene = cloud_to_msg(header, table)
    return out


def test_compassnet_node_topics_and_bad_input(spawn, ros_client, tiny_checkpoint):
    """Intent published before the node starts is received; outputs keep the header; bad clouds are survived."""
    intent_pub = ros_client.publisher(String, topics.INTENT, LATCHED)
    intent_pub.publish(String(data="I want to cut paper"))
    results = ros_client.subscribe(AffordanceCloud, topics.AFFORDANCE, RESULTS)
    node = spawn([NODE, "--ros-args", "-p", f"checkpoint:={tiny_checkpoint}", "-p", "torch_threads:=1"])
    node.wait_for_log("compassnet_node ready", timeout=60)
    node.wait_for_log("(text encoder ", timeout=5)  # the start-up line names the encoder in use
    objects_pub = ros_client.publisher(ObjectCloudArray, topics.OBJECTS, RESULTS)
    ros_client.wait_for_subscribers(objects_pub, timeout=30)
    objects_pub.publish(_frame(7))
    ros_client.wait_for(lambda: len(results) >= 1, 60, what="an AffordanceCloud")
    first = results[0]
    assert first.intent == "I want to cut paper"
    assert first.header.frame_id == "camera_color_optical_frame" and first.header.stamp.sec == 7
    cloud = msg_to_cloud(first.cloud)
    assert cloud["xyz"].shape == (400, 3) and set(np.unique(cloud["instance"])) == {3, 4}
    assert ((cloud["affordance"] >= 0) & (cloud["affordance"] <= 1)).all()
    assert list(first.instance_ids) == [3, 4] and len(first.instance_scores) == 2
    assert first.target_instance in (-1, 3, 4)

    intent_pub.publish(String(data="   "))
    node.wait_for_log("intent refused: the intent is empty", timeout=30)
    objects_pub.publish(_frame(8, with_bad=True))
    ros_client.wait_for(lambda: len(results) >= 2, 60, what="a second AffordanceCloud")
    second = results[1]
    assert second.intent == "I want to cut paper" and second.header.stamp.sec == 8
    assert msg_to_cloud(second.cloud)["xyz"].shape == (380, 3)  # NaN rows dropped, the empty object ignored
    assert np.isfinite(msg_to_cloud(second.cloud)["xyz"]).all()
    assert node.alive()


def test_compassnet_node_missing_checkpoint_stays_up(spawn, tmp_path):
    """A checkpoint path that does not exist is reported with the path; the process keeps running."""
    node = spawn([NODE, "--ros-args", "-p", f"checkpoint:={tmp_path / 'nope'}", "-p", "status_period:=0.5"])
    node.wait_for_log("could not be loaded", timeout=60)
    node.wait_for_log("CompassNet is not running", timeout=30)
    assert str(tmp_path / "nope") in node.log_text() and node.alive()
