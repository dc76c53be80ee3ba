"""Reliability of the running stack: no bad input or request crashes or freezes a node.

One stack (three node processes) serves every case: each bad input must give a clear log line, leave
every process alive, and the next valid camera frame must still get its own GraspResult. Then a
service flood, a 200-intent burst, an oversize frame, the bound sockets, and SIGTERM under load (last:
it ends the stack).
"""

from __future__ import annotations

import math
import signal
import subprocess
import sys
import threading
import time

import numpy as np
import pytest
from compass_common.camera import Intrinsics
from compass_common.ros.conversions import array_to_image, cloud_to_msg, intrinsics_to_camera_info
from compass_common.ros.qos import RESULTS
from integration.reliability_stack import INTENT, Stack, header
from ros_harness import bound_sockets, outside_loopback
from sensor_msgs.msg import Image, PointCloud2, PointField
from std_msgs.msg import String

from compass_common import topics
from compass_msgs.msg import AffordanceCloud, GraspResult, ObjectCloud, ObjectCloudArray

pytestmark = pytest.mark.ros


@pytest.fixture(scope="module")
def stack(tmp_path_factory):
    s = Stack(tmp_path_factory.mktemp("reliability"))
    try:
        s.start()
        s.valid_frame_answered(timeout=120)
        yield s
    finally:
        s.close()


# --------------------------------------------------------------------------- bad inputs


def _color(stack, **fields) -> Image:
    img = array_to_image(stack.frame.rgb, "rgb8")
    for k, v in fields.items():
        setattr(img, k, v)
    return img


def _info(stack, k=None, intrinsics=None):
    info = intrinsics_to_camera_info(intrinsics or stack.frame.intrinsics)
    if k is not None:
        info.k = k
    return info


def camera_case(node, text, **parts):
    """A bad camera frame (parts built from the stack), re-sent until `text` is logged."""

    def run(stack):
        since = len(stack.log(node))
        stack.wait_log(node, text, since, lambda: stack.send(stack.next_stamp(),
                                                             **{k: f(stack) for k, f in parts.items()}))

    return run


def _objects(stack, cloud: PointCloud2) -> ObjectCloudArray:
    h = header(stack.next_stamp())
    out = ObjectCloudArray(header=h)
    out.objects.append(ObjectCloud(header=h, instance_id=0, label="object", score=1.0, cloud=cloud))
    out.scene = cloud_to_msg(h, np.zeros((0, 3), np.float32))
    return out


def _cloud(n=64, fields=None) -> PointCloud2:
    pts = (np.random.default_rng(0).normal(scale=0.02, size=(n, 3)) + [0, 0, 0.6]).astype(np.float32)
    return cloud_to_msg(header(0), pts, fields)


def _broken(kind: str) -> PointCloud2:
    cloud = _cloud()
    if kind == "steps":
        cloud.row_step = 3
    elif kind == "no_z":
        cloud.fields = [f for f in cloud.fields if f.name != "z"]
    elif kind == "datatype":
        cloud.fields[0] = PointField(name="x", offset=0, datatype=99, count=1)
    elif kind == "length":
        cloud.data = cloud.data[:-7]
    return cloud


def topic_case(node, text, topic, msg_type, build, qos=RESULTS):
    """A bad message on one of the stack's topics, re-published until `text` is logged."""

    def run(stack):
        pub = stack.client.publisher(msg_type, topic, qos)
        stack.client.wait_for_subscribers(pub, timeout=30)
        since = len(stack.log(node))
        stack.wait_log(node, text, since, lambda: pub.publish(build(stack)))

    return run


def intent_case(text, intent, absent=None):
    """An intent on /intent; `absent` must not appear raw in the log (control / bidi characters)."""

    def run(stack):
        since = len(stack.log("compassnet_node"))
        stack.wait_log("compassnet_node", text, since, lambda: stack.intent.publish(String(data=intent)))
        if absent is not None:
            assert absent not in stack.log("compassnet_node")[since:]
        stack.intent.publish(String(data=INTENT))

    return run


def service_case(text, intent, timeout_s, status=None, absent=None):
    """A GetGrasp request: answered (a valid frame is sent meanwhile), `text` logged by grasp_node."""

    def run(stack):
        since = len(stack.log("grasp_node"))
        future = stack.call(intent, timeout_s)
        stack.wait_log("grasp_node", text, since)
        deadline = time.monotonic() + 60
        while not future.done() and time.monotonic() < deadline:
            stack.valid_frame_answered()
        assert future.done(), stack.tails()
        result = future.result().result
        if status is not None:
            assert result.status == status, result.reason
        if absent is not None:
            assert absent not in stack.log("grasp_node")[since:]
        stack.intent.publish(String(data=INTENT))

    return run


def _affordance(stack, kind):
    h = header(stack.next_stamp())
    n = 64
    fields = {"affordance": np.ones(n, np.float32)}
    if kind != "no_instance":
        fields["instance"] = np.zeros(n, np.int32)
    cloud = _cloud(n, fields)
    if kind == "length":
        cloud.data = cloud.data[:-5]
    return AffordanceCloud(header=h, intent=INTENT, cloud=cloud, instance_ids=[0], instance_scores=[1.0],
                           instance_labels=["object"], target_instance=0, max_affordance=1.0,
                           scene=cloud_to_msg(h, np.zeros((0, 3), np.float32)))


P, C, G = "perception_node", "compassnet_node", "grasp_node"
BIDI = "cut \u202eslices\u202c \x1b[31mred\x07"
CASES = {
    # colour image
    "color_yuv422": camera_case(P, "unsupported image encoding 'yuv422'",
                                color=lambda s: _color(s, encoding="yuv422")),
    "color_is_depth_encoding": camera_case(P, "'32FC1'; supported: bgr8, bgra8, mono8, rgb8, rgba8",
                                           color=lambda s: array_to_image(s.frame.depth, "32FC1")),
    "color_step_too_small": camera_case(P, "is smaller than a row", color=lambda s: _color(s, step=10)),
    "color_data_short": camera_case(P, "image data has 100 bytes",
                                    color=lambda s: _color(s, data=_color(s).data[:100])),
    "color_header_lies": camera_case(P, "image data has 0 bytes",
                                     color=lambda s: Image(encoding="rgb8", width=100000, height=100000,
                                                           step=300000)),
    "color_empty": camera_case(P, "image is empty", color=lambda s: Image(encoding="rgb8")),
    # camera info
    "info_k_zero": camera_case(P, "K is not a valid camera matrix", info=lambda s: _info(s, k=[0.0] * 9)),
    "info_k_nan": camera_case(P, "K is not a valid camera matrix: [nan",
                              info=lambda s: _info(s, k=[math.nan] + [0.0] * 8)),
    "info_other_size": camera_case(P, "CameraInfo and image do not match",
                                   info=lambda s: _info(s, intrinsics=Intrinsics(300, 300, 319.5, 239.5, 640, 480))),
    # depth
    "depth_all_nan": camera_case(P, "no valid pixel",
                                 depth=lambda s: array_to_image(np.full((240, 320), np.nan, np.float32), "32FC1")),
    "depth_all_zero": camera_case(P, "no valid pixel",
                                  depth=lambda s: array_to_image(np.zeros((240, 320), np.uint16), "16UC1")),
    "depth_mm_as_32FC1": camera_case(P, "depth unit error: median valid depth",
                                     depth=lambda s: array_to_image(
                                         np.nan_to_num(s.frame.depth * 1000).astype(np.float32), "32FC1")),
    "depth_m_as_16UC1": camera_case(P, "likely metres read as millimetres",
                                    depth=lambda s: array_to_image(
                                        np.nan_to_num(s.frame.depth).round().astype(np.uint16), "16UC1")),
    "depth_other_size": camera_case(P, "registered to colour",
                                    depth=lambda s: array_to_image(s.depth_mm[:120], "16UC1")),
    "depth_rgb8": camera_case(P, "depth image must be 16UC1 (mm) or 32FC1 (m)",
                              depth=lambda s: array_to_image(s.frame.rgb, "rgb8")),
    # /compass/objects (another publisher on the stack's internal topic)
    "objects_bad_steps": topic_case(C, "PointCloud2 steps are inconsistent", topics.OBJECTS, ObjectCloudArray,
                                    lambda s: _objects(s, _broken("steps"))),
    "objects_no_z": topic_case(C, "has no 'z' field", topics.OBJECTS, ObjectCloudArray,
                               lambda s: _objects(s, _broken("no_z"))),
    "objects_bad_datatype": topic_case(C, "unknown PointField datatype 99", topics.OBJECTS, ObjectCloudArray,
                                       lambda s: _objects(s, _broken("datatype"))),
    # /compass/affordance
    "affordance_no_instance": topic_case(G, "no 'instance' field", topics.AFFORDANCE, AffordanceCloud,
                                         lambda s: _affordance(s, "no_instance")),
    "affordance_data_short": topic_case(G, "PointCloud2 data has", topics.AFFORDANCE, AffordanceCloud,
                                        lambda s: _affordance(s, "length")),
    # /intent
    "intent_empty": intent_case("intent refused: the intent is empty", ""),
    "intent_whitespace": intent_case("intent refused: the intent is empty", " \t\n "),
    "intent_100kb": intent_case("more than max_intent_chars 300", "cut " * 25000),
    "intent_control_bidi": intent_case("intent: 'cut \\u202eslices\\u202c \\x1b[31mred\\x07'", BIDI, absent="\u202e"),
    # GetGrasp
    "service_timeout_inf": service_case("capped at 60 s", INTENT, math.inf),
    "service_timeout_1e12": service_case("capped at 60 s", INTENT, 1e12),
    "service_timeout_nan": service_case("waiting up to 2.0 s", INTENT, math.nan),
    "service_timeout_negative": service_case("waiting up to 2.0 s", INTENT, -5.0),
    "service_intent_empty": service_case("refused: the intent is empty", "  ", 1.0, GraspResult.ERROR),
    "service_intent_100kb": service_case("more than max_intent_chars 300", "x" * 100_000, 1.0, GraspResult.ERROR),
    "service_intent_control": service_case("\\u202e", BIDI, 0.5, absent="\u202e"),
}


@pytest.mark.parametrize("case", list(CASES))
def test_bad_input_is_logged_survived_and_the_next_frame_answered(stack, case):
    """Each bad input: its own clear log line, every node alive, the next valid frame gets a result."""
    CASES[case](stack)
    assert stack.alive(), stack.tails()
    result = stack.valid_frame_answered()
    assert result.intent == INTENT or case.startswith("service"), result
    assert "Traceback" not in stack.log(P) + stack.log(C) + stack.log(G), stack.tails()


# --------------------------------------------------------------------------- floods and limits


def test_service_flood_never_freezes_the_stack(stack):
    """40 requests asking 1e12 s at once: the excess is refused as busy, the rest answered by new frames."""
    futures = [stack.call(INTENT, 1e12) for _ in range(40)]
    stack.wait_log(G, "refused: busy", 0)
    started = time.monotonic()
    while not all(f.done() for f in futures):
        stack.valid_frame_answered()  # the data path keeps running while requests wait
        assert time.monotonic() - started < 90, stack.tails()
    results = [f.result().result for f in futures]
    busy = [r for r in results if "busy" in r.reason]
    answered = [r for r in results if r.status != GraspResult.ERROR or "frame rejected" in r.reason]
    assert busy and len(busy) + len(answered) == 40, [r.reason for r in results]
    assert stack.alive()


def test_intent_burst_keeps_the_last_intent(stack):
    """200 intents published back to back: the node survives and the next frame answers the last one."""
    before = len(stack.log(C))
    for k in range(200):
        stack.intent.publish(String(data=f"intent number {k} of the burst"))
    deadline = time.monotonic() + 60
    while stack.valid_frame_answered().intent != "intent number 199 of the burst":
        assert time.monotonic() < deadline, stack.tails()
    assert "intent: 'intent number 199 of the burst'" in stack.log(C)[before:]
    stack.intent.publish(String(data=INTENT))
    assert stack.alive()


def test_oversize_frame_is_announced_and_counted(stack):
    """A 4000x3000 frame (36 MB) cannot cross the transport: said at start-up, counted as lost when sent."""
    assert "samples larger than the 10 MiB shared-memory segment" in stack.log(P)
    big = array_to_image(np.zeros((3000, 4000, 3), np.uint8), "rgb8")
    stack.wait_log(P, "lost before delivery", 0, lambda: stack.color.publish(big))
    assert stack.alive()
    stack.valid_frame_answered()


def test_every_bound_socket_is_loopback(stack):
    """Under LOCALHOST every node socket is on 127.0.0.1 / ::1: none on 0.0.0.0, an interface or a multicast group.

    Each node says it applied the project's loopback profile; psutil lists what each process has bound.
    """
    assert stack.env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"
    for name, node in stack.nodes.items():
        assert "[compass_dds]: loopback only: Fast DDS profile" in node.log_text(), name
        sockets = bound_sockets(node.proc.pid)
        assert sockets, f"{name} has no socket at all"
        assert not outside_loopback(sockets), f"{name} binds outside loopback: {outside_loopback(sockets)}"


def test_sigterm_under_load_ends_every_node_within_2_s(stack):
    """Frames at 30 Hz and GetGrasp requests waiting: SIGTERM ends each node process within 2 s."""
    stop = threading.Event()

    def camera():
        while not stop.is_set():
            stack.send(stack.next_stamp())
            time.sleep(1 / 30)

    thread = threading.Thread(target=camera, daemon=True)
    thread.start()
    futures = [stack.call(INTENT, 600.0) for _ in range(8)]
    stack.wait_log(G, "waiting up to", 0)
    time.sleep(2.0)  # load running: frames in flight, requests waiting
    try:
        for name, node in stack.nodes.items():
            t0 = time.monotonic()
            node.proc.send_signal(signal.SIGTERM)
            try:
                node.proc.wait(timeout=2.0)
            except subprocess.TimeoutExpired:
                pytest.fail(f"{name} still running 2 s after SIGTERM:\n{node.log_text()[-3000:]}")
            assert time.monotonic() - t0 < 2.0
    finally:
        stop.set()
        thread.join(5)
    assert len(futures) == 8


# --------------------------------------------------------------------------- parameters


@pytest.mark.parametrize("args, text", [
    (["-p", "segmentr:=geometric"], "unknown parameter(s) 'segmentr'"),
    (["-p", "slop:=5.0"], "invalid parameter 'slop'"),
    (["-p", "depth_median_range:=[2.0, 1.0]"], "low < high"),
])
def test_bad_parameters_fail_the_start(spawn, args, text):
    """An unknown key or an invalid value ends the process with status 2 and says which parameter."""
    node = spawn([sys.executable, "-m", "compass_perception.ros.perception_node", "--ros-args", *args])
    assert node.proc.wait(timeout=120) == 2, node.log_text()
    assert text in node.log_text()


def test_stack_refuses_a_section_for_an_unknown_node(ros_env, tmp_path):
    """A misspelled node name in the stack's parameter file: exit 2 before any node starts."""
    params = tmp_path / "stack.yaml"
    params.write_text("percepton_node:\n  ros__parameters:\n    slop: 0.1\n")
    out = subprocess.run([sys.executable, "-m", "compass_bringup.ros.stack", "--params", str(params)],
                         env=ros_env, capture_output=True, text=True, timeout=120)
    assert out.returncode == 2 and "percepton_node" in out.stderr, out.stderr
