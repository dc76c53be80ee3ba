"""perception_node in its own process: objects published with the image header, bad input survived."""

from __future__ import annotations

import re
import subprocess
import sys
import time

import numpy as np
import pytest
from compass_common.camera import Intrinsics
from compass_common.ros.conversions import array_to_image, intrinsics_to_camera_info, msg_to_cloud
from compass_common.ros.qos import RESULTS
from sensor_msgs.msg import CameraInfo, Image
from std_msgs.msg import Header
from unit.perception.perception_synthetic import render_table_scene

from compass_common import topics
from compass_msgs.msg import ObjectCloudArray

pytestmark = pytest.mark.ros
NODE = [sys.executable, "-m", "compass_perception.ros.perception_node"]
FRAME_ID = "camera_color_optical_frame"


@pytest.fixture(scope="module")
def frame():
    return render_table_scene(320, 240)


def _header(sec: int) -> Header:
    header = Header(frame_id=FRAME_ID)
    header.stamp.sec, header.stamp.nanosec = sec, 250_000_000
    return header


class Camera:
    """Publishers of the three camera topics on the test client."""

    def __init__(self, client, depth=True):
        self.color = client.publisher(Image, topics.COLOR_IMAGE, RESULTS)
        self.info = client.publisher(CameraInfo, topics.CAMERA_INFO, RESULTS)
        self.depth = client.publisher(Image, topics.DEPTH_IMAGE, RESULTS) if depth else None
        for pub in (self.color, self.info, self.depth):
            if pub is not None:
                client.wait_for_subscribers(pub, timeout=30)

    def send(self, sec, rgb, intrinsics, depth=None, depth_encoding="16UC1", color_encoding="rgb8"):
        header = _header(sec)
        if isinstance(rgb, Image):
            color = rgb
            color.header = header
        else:
            color = array_to_image(rgb, color_encoding, header)
        self.info.publish(intrinsics_to_camera_info(intrinsics, header))
        if self.depth is not None and depth is not None:
            self.depth.publish(array_to_image(depth, depth_encoding, header))
        self.color.publish(color)


def _depth_mm(frame):
    return np.nan_to_num(frame.depth * 1000, nan=0).round().astype(np.uint16)


def _rejected(node) -> int:
    """The latest 'rejected N' of the node's periodic status line (0 before the first)."""
    counts = re.findall(r"frames: received \d+, .*rejected (\d+)", node.log_text())
    return int(counts[-1]) if counts else 0


def _dropped(node) -> int:
    """The latest 'dropped N' of the node's status line."""
    counts = re.findall(r"frames: received \d+, processed \d+, dropped (\d+)", node.log_text())
    return int(counts[-1]) if counts else 0


def _until(predicate, resend, timeout=30.0):
    """Re-send (best-effort inputs may drop a message) until predicate holds; no fixed sleeps."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        resend()
        stop = time.monotonic() + 1.0
        while time.monotonic() < stop:
            if predicate():
                return
            time.sleep(0.02)
    raise TimeoutError("condition not met")


def test_objects_published_with_the_image_header_and_bad_input_survived(spawn, ros_client, frame):
    """One message per matched frame: header kept, every object found; bad frames are logged and skipped."""
    node = spawn(NODE + ["--ros-args", "--params-file", "config/perception_node.yaml",
                         "-p", "points_per_object:=256", "-p", "status_period:=0.5",
                         "-p", "publish_debug_image:=true"])
    node.wait_for_log("perception_node ready", timeout=60)
    objects = ros_client.subscribe(ObjectCloudArray, topics.OBJECTS, RESULTS)
    debug = ros_client.subscribe(Image, topics.PERCEPTION_DEBUG_IMAGE, RESULTS)
    cam = Camera(ros_client)
    depth = _depth_mm(frame)
    _until(lambda: len(objects) > 0, lambda: cam.send(100, frame.rgb, frame.intrinsics, depth))
    msg = objects[-1]
    assert msg.header.frame_id == FRAME_ID and msg.header.stamp.sec == 100
    assert msg.header.stamp.nanosec == 250_000_000
    assert len(msg.objects) == frame.n_objects
    for obj in msg.objects:
        assert obj.header.frame_id == FRAME_ID and obj.label == "object"
        cloud = msg_to_cloud(obj.cloud)
        assert cloud["xyz"].shape == (256, 3) and cloud["rgb"].shape == (256, 3)
        assert np.allclose(cloud["xyz"].mean(axis=0), [obj.centroid.x, obj.centroid.y, obj.centroid.z],
                           atol=1e-5)
        assert 0.3 < obj.centroid.z < 1.2 and obj.n_mask_pixels > 100
    assert sorted(o.instance_id for o in msg.objects) == list(range(frame.n_objects))
    assert msg_to_cloud(msg.scene)["xyz"].shape[0] > 100
    ros_client.wait_for(lambda: len(debug) > 0, timeout=10, what="debug image")
    assert debug[-1].encoding == "rgb8" and debug[-1].width == 320 and debug[-1].header.stamp.sec == 100

    wrong_size = Intrinsics(300.0, 300.0, 159.5, 119.5, 640, 480)
    yuv = array_to_image(frame.rgb, "rgb8")
    yuv.encoding = "yuv422"
    empty = Image(encoding="rgb8", height=0, width=0, step=0)
    bad = [
        (lambda s: cam.send(s, frame.rgb, wrong_size, depth), "CameraInfo and image do not match"),
        (lambda s: cam.send(s, yuv, frame.intrinsics, depth), "unsupported image encoding 'yuv422'"),
        (lambda s: cam.send(s, frame.rgb, frame.intrinsics, np.full((240, 320), np.nan, np.float32), "32FC1"),
         "no valid pixel"),
        (lambda s: cam.send(s, frame.rgb, frame.intrinsics, np.zeros((240, 320), np.uint16)), "no valid pixel"),
        (lambda s: cam.send(s, empty, frame.intrinsics, depth), "image is empty"),
        (lambda s: cam.send(s, frame.rgb, frame.intrinsics, depth[:120]), "registered to colour"),
    ]
    for k, (send, text) in enumerate(bad):
        # Each case must be rejected (counted) and its reason logged; identical reasons are logged once
        # per status period, so the count, not the log line, proves this very frame was rejected.
        before = _rejected(node)
        _until(lambda text=text, before=before: text in node.log_text() and _rejected(node) > before,
               lambda send=send, k=k: send(200 + k), timeout=20)
        assert node.alive(), node.log_text()
    # Still working after the bad frames, and the counts are reported.
    before = len(objects)
    _until(lambda: len(objects) > before, lambda: cam.send(300, frame.rgb, frame.intrinsics, depth))
    assert objects[-1].header.stamp.sec == 300 and len(objects[-1].objects) == frame.n_objects
    # A burst faster than processing: only the latest frames are processed, the rest counted as dropped.
    for sec in range(400, 420):
        cam.send(sec, frame.rgb, frame.intrinsics, depth)
    _until(lambda: objects[-1].header.stamp.sec == 419, lambda: cam.send(419, frame.rgb, frame.intrinsics, depth))
    processed = [m.header.stamp.sec for m in objects if 400 <= m.header.stamp.sec < 419]
    assert len(processed) < 19
    ros_client.wait_for(lambda: _dropped(node) > 0, timeout=10, what="dropped frames in the status line")
    assert "Traceback" not in node.log_text()


def test_missing_weights_keep_the_node_up_and_reported(spawn, ros_client, frame, tmp_path):
    """grounded_sam without weights: configure fails naming the parameter and path; the node stays up.

    It stays unconfigured (nothing subscribed, so no frame is taken for an abstention), repeating why.
    """
    missing = tmp_path / "no_gdino"
    node = spawn(NODE + ["--ros-args", "-p", "segmenter:=grounded_sam", "-p", "status_period:=0.3",
                         "-p", f"grounded_sam.grounding_dino_path:={missing}"])
    node.wait_for_log("NOT READY", timeout=60)
    log = node.log_text()
    assert "grounding_dino_path" in log and str(missing) in log and "huggingface-cli download" in log
    assert ros_client.lifecycle_state("perception_node") == "unconfigured"
    assert ros_client.node.count_subscribers(topics.COLOR_IMAGE) == 0
    ros_client.wait_for(lambda: node.log_text().count("perception is not running") >= 2, timeout=20,
                        what="the reason repeated every status period")
    assert node.alive()


def test_missing_depth_stream_is_explained(spawn, ros_client, frame):
    """Colour and CameraInfo without depth: frames count as dropped and the log names the silent topic."""
    node = spawn(NODE + ["--ros-args", "-p", "status_period:=0.3"])
    node.wait_for_log("perception_node ready", timeout=60)
    cam = Camera(ros_client, depth=False)
    def explained() -> bool:  # the warning comes just before the status line of the same period
        counts = re.findall(r"frames: received (\d+), processed (\d+)", node.log_text())
        return (f"nothing received on {topics.DEPTH_IMAGE}" in node.log_text() and bool(counts)
                and int(counts[-1][0]) > 0)

    _until(explained, lambda: cam.send(11, frame.rgb, frame.intrinsics), timeout=20)
    received, processed = re.findall(r"frames: received (\d+), processed (\d+)", node.log_text())[-1]
    assert processed == "0" and node.alive()


def test_a_frame_with_no_object_is_published_and_explained(spawn, ros_client, frame):
    """A workspace that ends before the table: the empty result is published, counted and its reason logged."""
    node = spawn(NODE + ["--ros-args", "-p", "status_period:=0.3", "-p", "workspace.z_max:=0.3"])
    node.wait_for_log("perception_node ready", timeout=60)
    got = ros_client.subscribe(ObjectCloudArray, topics.OBJECTS, RESULTS)
    cam = Camera(ros_client)
    _until(lambda: got and "processed with no object 1" in node.log_text(),
           lambda: cam.send(12, frame.rgb, frame.intrinsics, _depth_mm(frame)), timeout=30)
    assert got[-1].objects == [] and got[-1].header.stamp.sec == 12
    assert "no object was segmented" in node.log_text() and "(workspace z 0.1-0.3 m)" in node.log_text()
    assert node.alive()

def test_invalid_parameters_fail_the_start(spawn):
    """An inconsistent parameter is logged with its name and the process ends with status 2."""
    node = spawn(NODE + ["--ros-args", "-p", "use_depth:=false", "-p", "status_period:=0.3"])
    assert node.proc.wait(timeout=60) == 2
    assert "depth_source 'sensor' needs use_depth true" in node.log_text()


def test_help_lists_parameters():
    """--help works without a ROS graph and lists the parameters with defaults."""
    out = subprocess.run(NODE + ["--help"], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0
    assert "geometric.cluster_eps (0.004)" in out.stdout and "slop (0.05)" in out.stdout
