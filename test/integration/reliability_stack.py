"""A running Compass stack for the reliability tests: the three nodes as processes, a camera and a client.

One stack serves many bad inputs (starting CompassNet costs seconds on 2 cores). Every process runs with
ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST, as the project documents; each Compass process makes that loopback
only itself (compass_common.ros.dds), which the socket test checks.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np
from compass_common.ros.conversions import array_to_image, intrinsics_to_camera_info
from compass_common.ros.qos import LATCHED, RESULTS
from compass_grasp.ros.grasp_node import SERVICE_QOS
from ros_harness import REPO, NodeProcess, RosClient, isolated_ros_env, next_domain_id, wait_until
from sensor_msgs.msg import CameraInfo, Image
from std_msgs.msg import Header, String
from unit.perception.perception_synthetic import render_table_scene

from compass_common import topics
from compass_msgs.msg import GraspResult
from compass_msgs.srv import GetGrasp

NODES = {
    "perception_node": "compass_perception.ros.perception_node",
    "compassnet_node": "compass_perception.ros.compassnet_node",
    "grasp_node": "compass_grasp.ros.grasp_node",
}
INTENT = "store homemade jam"
FRAME_ID = "camera_color_optical_frame"


def header(sec: int) -> Header:
    h = Header(frame_id=FRAME_ID)
    h.stamp.sec, h.stamp.nanosec = sec, 500_000_000
    return h


class Stack:
    """The three nodes, a client with a camera's publishers, and the results it received."""

    def __init__(self, log_dir: Path, extra_args: tuple[str, ...] = ()):
        domain = next_domain_id()
        self.env = isolated_ros_env(domain, log_dir)
        self.nodes = {
            name: NodeProcess([sys.executable, "-m", module, "--ros-args", "--params-file", "config/stack.yaml",
                               "-p", "status_period:=0.5", *extra_args], self.env, log_dir / f"{name}.log")
            for name, module in NODES.items()
        }
        self.client = RosClient(domain, "reliability_client")
        self.frame = render_table_scene(320, 240)
        self.depth_mm = np.nan_to_num(self.frame.depth * 1000, nan=0).round().astype(np.uint16)
        self.results = self.client.subscribe(GraspResult, topics.GRASP_RESULT, RESULTS)
        self.color = self.client.publisher(Image, topics.COLOR_IMAGE, RESULTS)
        self.info = self.client.publisher(CameraInfo, topics.CAMERA_INFO, RESULTS)
        self.depth = self.client.publisher(Image, topics.DEPTH_IMAGE, RESULTS)
        self.intent = self.client.publisher(String, topics.INTENT, LATCHED)
        # as deep as the node's queue, so a flood from this client is not cut down on the client's side
        self.service = self.client.node.create_client(GetGrasp, topics.GET_GRASP_SERVICE, qos_profile=SERVICE_QOS)
        self._stamp = 1000

    def start(self) -> None:
        """Wait for every node to be ready and connected, then set the intent."""
        for name, node in self.nodes.items():
            node.wait_for_log(f"{name} ready", timeout=180)
        for pub in (self.color, self.info, self.depth, self.intent):
            self.client.wait_for_subscribers(pub, timeout=60)
        assert self.service.wait_for_service(timeout_sec=60)
        self.intent.publish(String(data=INTENT))

    def next_stamp(self) -> int:
        self._stamp += 1
        return self._stamp

    def send(self, sec: int, color: Image | None = None, info: CameraInfo | None = None,
             depth: Image | None = None) -> None:
        """One camera frame at `sec`; each part defaults to the valid rendered one."""
        h = header(sec)
        info = intrinsics_to_camera_info(self.frame.intrinsics) if info is None else info
        depth = array_to_image(self.depth_mm, "16UC1") if depth is None else depth
        color = array_to_image(self.frame.rgb, "rgb8") if color is None else color
        for pub, msg in ((self.info, info), (self.depth, depth), (self.color, color)):
            msg.header = h
            pub.publish(msg)

    def answered(self, sec: int) -> GraspResult | None:
        """The stack's result for the frame stamped `sec` that is not a refusal of the frame, if any."""
        for r in list(self.results):
            if r.header.stamp.sec == sec and "frame rejected" not in r.reason:
                return r
        return None

    def valid_frame_answered(self, timeout: float = 60.0) -> GraspResult:
        """Send valid frames (best effort may drop one) until one gets its own result."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            sec = self.next_stamp()
            self.send(sec)
            stop = time.monotonic() + 3.0
            while time.monotonic() < stop:
                got = self.answered(sec)
                if got is not None:
                    return got
                time.sleep(0.05)
        raise TimeoutError(f"no valid frame answered within {timeout} s:\n" + self.tails())

    def call(self, intent: str, timeout_s: float):
        """Start a GetGrasp call; returns its future."""
        return self.service.call_async(GetGrasp.Request(intent=intent, timeout_s=timeout_s))

    def log(self, name: str) -> str:
        return self.nodes[name].log_text()

    def alive(self) -> bool:
        return all(n.alive() for n in self.nodes.values())

    def tails(self) -> str:
        return "\n".join(f"--- {n}\n{p.log_text()[-3000:]}" for n, p in self.nodes.items())

    def wait_log(self, name: str, text: str, since: int, resend=None, timeout: float = 30.0) -> None:
        """Wait for `text` in node `name`'s log after offset `since`, calling `resend` each second."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if resend is not None:
                resend()
            stop = time.monotonic() + 1.0
            while time.monotonic() < stop:
                if text in self.log(name)[since:]:
                    return
                assert self.nodes[name].alive(), self.tails()
                time.sleep(0.05)
        raise TimeoutError(f"{text!r} not logged by {name}:\n" + self.log(name)[since:][-4000:])

    def close(self) -> None:
        for node in self.nodes.values():
            node.stop(timeout=5.0)
        self.client.close()


def rss_mb(pid: int) -> float:
    """Resident memory of a process (MB)."""
    import psutil

    return psutil.Process(pid).memory_info().rss / 1e6


__all__ = ["REPO", "Stack", "header", "rss_mb", "wait_until"]
