"""Shared pytest fixtures: isolated DDS per test, node processes that are always torn down, a ROS client."""

from __future__ import annotations

import os
from collections.abc import Iterator
from pathlib import Path

import pytest
from ros_harness import DDS_PROFILE, NodeProcess, RosClient, isolated_ros_env, next_domain_id

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("HF_HUB_OFFLINE", "1")
# Loopback-only discovery for anything this test process itself starts, before rclpy is ever imported.
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
if not os.environ.get("FASTRTPS_DEFAULT_PROFILES_FILE"):
    os.environ["FASTRTPS_DEFAULT_PROFILES_FILE"] = str(DDS_PROFILE)


@pytest.fixture
def ros_env(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> dict[str, str]:
    """A unique ROS_DOMAIN_ID, LOCALHOST discovery and a temporary ROS_LOG_DIR, set in os.environ too."""
    log_dir = tmp_path / "ros_log"
    log_dir.mkdir()
    env = isolated_ros_env(next_domain_id(), log_dir)
    for key in ("ROS_AUTOMATIC_DISCOVERY_RANGE", "ROS_DOMAIN_ID", "ROS_LOG_DIR"):
        monkeypatch.setenv(key, env[key])
    return env


@pytest.fixture
def spawn(ros_env: dict[str, str], tmp_path: Path) -> Iterator:
    """Factory starting commands in the test's environment; every process is stopped at teardown."""
    procs: list[NodeProcess] = []

    def start(cmd: list[str], extra_env: dict[str, str] | None = None) -> NodeProcess:
        env = {**ros_env, **(extra_env or {})}
        proc = NodeProcess(cmd, env, tmp_path / f"proc{len(procs)}_{Path(cmd[-1]).name[:40]}.log")
        procs.append(proc)
        return proc

    yield start
    for proc in reversed(procs):
        proc.stop()


@pytest.fixture
def ros_client(ros_env: dict[str, str]) -> Iterator[RosClient]:
    """An rclpy node on the test's domain, spinning in a background thread."""
    client = RosClient(int(ros_env["ROS_DOMAIN_ID"]))
    yield client
    client.close()
