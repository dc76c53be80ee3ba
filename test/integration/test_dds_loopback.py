"""LOCALHOST means loopback only for a Compass node, and plain ROS 2 tools still reach it.

A plain tool is rclpy started with `rclpy.init()` and no Fast DDS profile, as `ros2 topic echo` would be:
rmw_fastrtps's own LOCALHOST mode, whose UDP transport binds 0.0.0.0 (the reason compass_common.ros.dds
exists). Both keep discovery unicast to 127.0.0.1, so they find each other.
"""

from __future__ import annotations

import subprocess
import sys

import pytest
from ros_harness import NodeProcess, bound_sockets, outside_loopback

pytestmark = pytest.mark.ros

PLAIN_TOOL = """
import time
import psutil
import rclpy
rclpy.init()
node = rclpy.create_node("plain_ros_tool")
deadline = time.monotonic() + 60
while "grasp_node" not in node.get_node_names() and time.monotonic() < deadline:
    rclpy.spin_once(node, timeout_sec=0.1)
print("found" if "grasp_node" in node.get_node_names() else "missing",
      *sorted({c.laddr.ip for c in psutil.Process().net_connections(kind="inet")}))
"""


def test_node_binds_loopback_only_and_a_plain_tool_discovers_it(ros_env, tmp_path):
    """grasp_node under LOCALHOST without a profile, as a user starts it: loopback only; a plain tool finds it."""
    env = {k: v for k, v in ros_env.items() if k != "FASTRTPS_DEFAULT_PROFILES_FILE"}
    assert env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"
    node = NodeProcess([sys.executable, "-m", "compass_grasp.ros.grasp_node"], env, tmp_path / "grasp_node.log")
    try:
        node.wait_for_log("grasp_node ready", timeout=60)
        tool = subprocess.run([sys.executable, "-c", PLAIN_TOOL], env=env, capture_output=True, text=True,
                              timeout=120)
        assert tool.returncode == 0, tool.stderr
        found, *addresses = tool.stdout.split()
        assert found == "found", f"a plain rclpy tool did not discover grasp_node: {tool.stdout}{tool.stderr}"
        assert "0.0.0.0" in addresses, f"rmw_fastrtps's LOCALHOST mode no longer binds 0.0.0.0: {addresses}"
        assert "[compass_dds]: loopback only" in node.log_text()
        sockets = bound_sockets(node.proc.pid)
        assert sockets and not outside_loopback(sockets), f"grasp_node binds {sockets}"
    finally:
        node.stop()
