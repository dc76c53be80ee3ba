"""The nodes as lifecycle nodes, each in its own process, driven through the lifecycle services.

A plain start is active at once; with autostart false a node waits unconfigured, and the transitions a
lifecycle manager (or `ros2 lifecycle set`) asks for load, gate and free as documented: nothing is
subscribed or published while unconfigured, inputs that come while inactive are counted as ignored and
answer nothing, and a node configured again after cleanup works again.
"""

import sys
from pathlib import Path

import numpy as np
import pytest
from compass_common.ros.conversions import cloud_to_msg
from compass_common.ros.qos import LATCHED, RESULTS
from compass_grasp.synthetic import four_object_scene
from std_msgs.msg import Header, String

from compass_common import topics
from compass_msgs.msg import AffordanceCloud, GraspResult, ObjectCloud, ObjectCloudArray
from compass_msgs.srv import GetGrasp

pytestmark = pytest.mark.ros
BIN = Path(sys.executable).parent
# Bounds, not waits: importing torch and loading the shipped checkpoint took 90 s and more on the 2-core
# machine under a load of 7 (a few seconds when idle).
START_S = 200
MANUAL = ["--ros-args", "-p", "autostart:=false", "-p", "status_period:=0.3"]


@pytest.fixture(scope="module")
def scene():
    return four_object_scene(2048, seed=5)


def _header(sec: int) -> Header:
    h = Header(frame_id="camera_color_optical_frame")
    h.stamp.sec = sec
    return h


def _affordance(scene, sec: int) -> AffordanceCloud:
    h = _header(sec)
    fields = {"affordance": np.ones(len(scene.points), np.float32), "instance": scene.instance.astype(np.int32)}
    return AffordanceCloud(header=h, intent="pick up the mug", cloud=cloud_to_msg(h, scene.points, fields=fields),
                           instance_ids=[0, 1, 2, 3], instance_scores=[0.9, 0.1, 0.1, 0.1],
                           instance_labels=["mug", "box", "can", "knife"], target_instance=0, max_affordance=1.0,
                           scene=cloud_to_msg(h, scene.scene_points))


def _objects(sec: int) -> ObjectCloudArray:
    h = _header(sec)
    rng = np.random.default_rng(sec)
    out = ObjectCloudArray(header=h)
    for i, centre in enumerate(([0.1, 0.0, 0.6], [-0.1, 0.0, 0.65])):
        pts = (rng.normal(scale=0.02, size=(200, 3)) + centre).astype(np.float32)
        out.objects.append(ObjectCloud(header=h, instance_id=i, label="object", score=1.0, cloud=cloud_to_msg(h, pts)))
    out.scene = cloud_to_msg(h, np.c_[rng.uniform(-0.3, 0.3, (800, 2)), np.full(800, 0.7)].astype(np.float32))
    return out


@pytest.mark.parametrize("node", ["perception_node", "compassnet_node", "grasp_node"])
def test_plain_start_is_active(spawn, ros_client, node):
    """The console script with no arguments configures and activates: state active, outputs advertised."""
    proc = spawn([str(BIN / node)])
    proc.wait_for_log(f"{node} ready", timeout=START_S)
    assert ros_client.lifecycle_state(node) == "active"
    output = {"perception_node": topics.OBJECTS, "compassnet_node": topics.AFFORDANCE,
              "grasp_node": topics.GRASP_RESULT}[node]
    ros_client.wait_for_publishers(output, timeout=30)


def test_grasp_node_transitions_gate_publishing(spawn, ros_client, scene):
    """Configure / activate / deactivate / cleanup / configure again / shutdown through ~/change_state."""
    results = ros_client.subscribe(GraspResult, topics.GRASP_RESULT, RESULTS)
    node = spawn([sys.executable, "-m", "compass_grasp.ros.grasp_node", *MANUAL])
    node.wait_for_log("waiting for a lifecycle manager", timeout=START_S)
    assert ros_client.lifecycle_state("grasp_node") == "unconfigured"
    assert ros_client.node.count_publishers(topics.GRASP_RESULT) == 0
    assert ros_client.node.count_subscribers(topics.AFFORDANCE) == 0
    refused = ros_client.call(GetGrasp, topics.GET_GRASP_SERVICE, GetGrasp.Request(intent="pick up the mug"))
    assert refused.result.status == GraspResult.ERROR and "unconfigured, not active" in refused.result.reason

    assert ros_client.change_state("grasp_node", "configure")
    assert ros_client.lifecycle_state("grasp_node") == "inactive"
    pub = ros_client.publisher(AffordanceCloud, topics.AFFORDANCE, RESULTS)
    ros_client.wait_for_subscribers(pub, timeout=30)
    ros_client.wait_for_publishers(topics.GRASP_RESULT, timeout=30)
    pub.publish(_affordance(scene, 1))
    node.wait_for_log("1 inputs ignored", timeout=30)  # received, counted, not planned
    refused = ros_client.call(GetGrasp, topics.GET_GRASP_SERVICE, GetGrasp.Request(intent="pick up the mug"))
    assert "inactive, not active" in refused.result.reason

    assert ros_client.change_state("grasp_node", "activate")
    pub.publish(_affordance(scene, 2))
    ros_client.wait_for(lambda: any(r.header.stamp.sec == 2 for r in results), 60, what="a result while active")

    assert ros_client.change_state("grasp_node", "deactivate")
    pub.publish(_affordance(scene, 3))
    node.wait_for_log("2 inputs ignored", timeout=30)
    assert [r.header.stamp.sec for r in results] == [2]  # nothing for the inputs that came while inactive

    assert ros_client.change_state("grasp_node", "cleanup")
    assert ros_client.lifecycle_state("grasp_node") == "unconfigured"
    ros_client.wait_for(lambda: ros_client.node.count_subscribers(topics.AFFORDANCE) == 0, 30,
                        what="the subscription gone after cleanup")
    assert ros_client.change_state("grasp_node", "configure") and ros_client.change_state("grasp_node", "activate")
    ros_client.wait_for_subscribers(pub, timeout=30)
    pub.publish(_affordance(scene, 4))
    ros_client.wait_for(lambda: any(r.header.stamp.sec == 4 for r in results), 60, what="a result after re-configure")

    assert ros_client.change_state("grasp_node", "shutdown")
    assert ros_client.lifecycle_state("grasp_node") == "finalized"
    node.wait_for_log("shut down (finalized)", timeout=10)
    assert node.alive() and "Traceback" not in node.log_text()
    assert node.stop() == 0


def test_compassnet_node_loads_on_configure_and_keeps_the_intent_while_inactive(spawn, ros_client):
    """The model loads on configure and is freed on cleanup.

    Objects that come while inactive are ignored; an intent is kept and used once the node is active.
    """
    results = ros_client.subscribe(AffordanceCloud, topics.AFFORDANCE, RESULTS)
    node = spawn([str(BIN / "compassnet_node"), *MANUAL])
    node.wait_for_log("waiting for a lifecycle manager", timeout=START_S)
    assert "CompassNet loaded" not in node.log_text()
    assert ros_client.change_state("compassnet_node", "configure", timeout=START_S)
    assert "CompassNet loaded" in node.log_text()
    objects = ros_client.publisher(ObjectCloudArray, topics.OBJECTS, RESULTS)
    intent = ros_client.publisher(String, topics.INTENT, LATCHED)
    ros_client.wait_for_subscribers(objects, timeout=30)
    intent.publish(String(data="I want to cut paper"))
    node.wait_for_log("nothing runs until active", timeout=30)
    objects.publish(_objects(5))
    node.wait_for_log("1 inputs ignored", timeout=30)
    assert results == []

    assert ros_client.change_state("compassnet_node", "activate")
    objects.publish(_objects(6))
    ros_client.wait_for(lambda: len(results) >= 1, 60, what="an AffordanceCloud once active")
    assert [r.header.stamp.sec for r in results] == [6] and results[0].intent == "I want to cut paper"

    assert ros_client.change_state("compassnet_node", "deactivate")
    assert ros_client.change_state("compassnet_node", "cleanup")
    node.wait_for_log("cleaned up: models freed", timeout=30)
    assert ros_client.lifecycle_state("compassnet_node") == "unconfigured" and node.alive()


def test_perception_node_subscribes_only_once_configured(spawn, ros_client):
    """Unconfigured: no camera subscription (no frame is taken); configure subscribes, cleanup unsubscribes."""
    node = spawn([sys.executable, "-m", "compass_perception.ros.perception_node", *MANUAL])
    node.wait_for_log("waiting for a lifecycle manager", timeout=START_S)
    assert ros_client.node.count_subscribers(topics.COLOR_IMAGE) == 0
    assert ros_client.change_state("perception_node", "configure", timeout=START_S)
    ros_client.wait_for(lambda: ros_client.node.count_subscribers(topics.COLOR_IMAGE) == 1, 30,
                        what="the colour subscription")
    assert ros_client.lifecycle_state("perception_node") == "inactive"
    assert ros_client.change_state("perception_node", "cleanup")
    ros_client.wait_for(lambda: ros_client.node.count_subscribers(topics.COLOR_IMAGE) == 0, 30,
                        what="no colour subscription after cleanup")
    assert node.alive() and "Traceback" not in node.log_text()


def test_cleanup_releases_the_model(ros_env):
    """After cleanup no reference to the CompassNet module is left, so its memory can be returned.

    Configure then loads a new one.
    """
    import gc
    import weakref

    import rclpy
    from compass_perception.ros.compassnet_node import CompassNetNode
    from rclpy.lifecycle import TransitionCallbackReturn

    rclpy.init(args=["compassnet_node", "--ros-args", "-p", "autostart:=false"],
               domain_id=int(ros_env["ROS_DOMAIN_ID"]))
    node = CompassNetNode()
    try:
        assert node.trigger_configure() == TransitionCallbackReturn.SUCCESS
        model = weakref.ref(node.stage.predictor.model)
        assert model() is not None
        assert node.trigger_cleanup() == TransitionCallbackReturn.SUCCESS
        gc.collect()
        assert node.stage is None and model() is None
        assert node.trigger_configure() == TransitionCallbackReturn.SUCCESS
        assert node.stage.predictor.model is not None
    finally:
        node.destroy_node()
        rclpy.shutdown()
