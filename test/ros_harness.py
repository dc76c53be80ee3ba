"""Test harness for real ROS 2 processes: DDS isolation, node processes, an in-test rclpy client.

Isolation: every test gets its own ROS_DOMAIN_ID, discovery limited to localhost and a temporary
ROS_LOG_DIR, so tests never see each other's traffic and nothing leaves loopback. Waiting is always on
a condition with a timeout (discovery between fresh processes can take ~2.5 s), never a fixed sleep.
"""

from __future__ import annotations

import ipaddress
import itertools
import os
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Sequence
from pathlib import Path

from compass_common.ros.node import BackgroundNode

REPO = Path(__file__).resolve().parents[1]
DDS_PROFILE = REPO / "config" / "fastdds_localhost.xml"
_domain_counter = itertools.count()


def next_domain_id() -> int:
    """A ROS_DOMAIN_ID unlikely to be shared with a concurrent test run.

    In 10..99, or in the range LOW-HIGH that COMPASS_TEST_DOMAINS sets (test runs side by side on one
    machine each take a range of their own).
    """
    low, high = 10, 99
    if os.environ.get("COMPASS_TEST_DOMAINS"):
        low, high = (int(v) for v in os.environ["COMPASS_TEST_DOMAINS"].split("-"))
    return low + (os.getpid() * 7 + next(_domain_counter)) % (high - low + 1)


def isolated_ros_env(domain_id: int, log_dir: Path, base: dict[str, str] | None = None) -> dict[str, str]:
    """Environment for one test: loopback discovery, its own domain and log folder, one BLAS thread."""
    env = dict(os.environ if base is None else base)
    env.update(
        ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
        ROS_DOMAIN_ID=str(domain_id),
        ROS_LOG_DIR=str(log_dir),
        RCUTILS_LOGGING_BUFFERED_STREAM="0",
        PYTHONUNBUFFERED="1",
        OMP_NUM_THREADS=env.get("OMP_NUM_THREADS", "1"),
        HF_HUB_OFFLINE="1",
        TRANSFORMERS_OFFLINE="1",
    )
    env.pop("ROS_LOCALHOST_ONLY", None)
    # The project's Fast DDS profile: big shared-memory segment (whole images in one piece), UDP on loopback.
    if not env.get("FASTRTPS_DEFAULT_PROFILES_FILE"):
        env["FASTRTPS_DEFAULT_PROFILES_FILE"] = str(DDS_PROFILE)
    return env


def wait_until(predicate: Callable[[], bool], timeout: float, interval: float = 0.02, what: str = "") -> None:
    """Poll `predicate` until it is true; raise TimeoutError naming `what` after `timeout` seconds."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return
        time.sleep(interval)
    if predicate():
        return
    raise TimeoutError(f"timed out after {timeout:.1f} s waiting for {what or predicate}")


class NodeProcess:
    """A command run in its own process group with the test's environment; output goes to a log file."""

    def __init__(self, cmd: Sequence[str], env: dict[str, str], log_path: Path, cwd: Path = REPO):
        self.cmd = list(cmd)
        self.log_path = log_path
        self._log = open(log_path, "w")  # noqa: SIM115 - closed in stop()
        self.proc = subprocess.Popen(
            self.cmd, env=env, cwd=cwd, stdout=self._log, stderr=subprocess.STDOUT, start_new_session=True
        )

    def log_text(self) -> str:
        """Everything the process printed so far."""
        self._log.flush()
        return self.log_path.read_text(errors="replace")

    def alive(self) -> bool:
        """True while the process runs."""
        return self.proc.poll() is None

    def wait_for_log(self, text: str, timeout: float) -> None:
        """Wait until `text` appears in the output; fail early with the log when the process dies."""

        def seen() -> bool:
            if text in self.log_text():
                return True
            if not self.alive():
                raise RuntimeError(f"{self.cmd[0]} exited with {self.proc.returncode}:\n{self.log_text()}")
            return False

        wait_until(seen, timeout, interval=0.05, what=f"{text!r} in the output of {' '.join(self.cmd)}")

    def stop(self, timeout: float = 10.0) -> int | None:
        """SIGINT (clean rclpy shutdown), then SIGTERM, then SIGKILL for the whole process group."""
        for sig, wait in ((signal.SIGINT, timeout), (signal.SIGTERM, 3.0), (signal.SIGKILL, 3.0)):
            if self.proc.poll() is not None:
                break
            try:
                os.killpg(self.proc.pid, sig)
            except ProcessLookupError:
                break
            try:
                self.proc.wait(wait)
            except subprocess.TimeoutExpired:
                continue
        self._log.close()
        return self.proc.returncode


def python_cmd(*args: str) -> list[str]:
    """A command running the test interpreter (the venv's Python) with `args`."""
    return [sys.executable, *args]


def bound_sockets(pid: int) -> list[tuple[str, str, int]]:
    """(udp|tcp, address, port) of every inet socket the process has bound (psutil reads /proc/net)."""
    import psutil

    return [("udp" if conn.type == 2 else "tcp", conn.laddr.ip, conn.laddr.port)
            for conn in psutil.Process(pid).net_connections(kind="inet")]


def outside_loopback(sockets: Sequence[tuple[str, str, int]]) -> list[tuple[str, str, int]]:
    """The sockets bound anywhere but 127.0.0.0/8 and ::1: 0.0.0.0, an interface's address, a multicast group."""
    return [s for s in sockets if not ipaddress.ip_address(s[1]).is_loopback]


class RosClient(BackgroundNode):
    """An rclpy node in its own context, spun by a background thread, for talking to nodes under test."""

    def __init__(self, domain_id: int, name: str = "compass_test_client"):
        super().__init__(name, domain_id)
        self._lock = threading.Lock()

    def publisher(self, msg_type, topic: str, qos=10):
        """Create a publisher on the client node."""
        return self.node.create_publisher(msg_type, topic, qos)

    def subscribe(self, msg_type, topic: str, qos=10, raw: bool = False) -> list:
        """Subscribe and return a list that fills with received messages (thread-safe appends)."""
        received: list = []

        def callback(msg) -> None:
            with self._lock:
                received.append(msg)

        self.node.create_subscription(msg_type, topic, callback, qos, raw=raw)
        return received

    def wait_for(self, predicate: Callable[[], bool], timeout: float, what: str = "") -> None:
        """Wait for a condition on received data."""
        wait_until(predicate, timeout, what=what)

    def wait_for_subscribers(self, publisher, n: int = 1, timeout: float = 15.0) -> None:
        """Wait until `publisher` is matched with at least `n` subscriptions (discovery done)."""
        wait_until(
            lambda: publisher.get_subscription_count() >= n,
            timeout,
            what=f"{n} subscriber(s) on {publisher.topic_name}",
        )

    def wait_for_publishers(self, topic: str, n: int = 1, timeout: float = 15.0) -> None:
        """Wait until `topic` has at least `n` publishers."""
        wait_until(lambda: self.node.count_publishers(topic) >= n, timeout, what=f"{n} publisher(s) on {topic}")

    def call(self, srv_type, name: str, request, timeout: float = 30.0):
        """Call service `name` once it is available; the response (TimeoutError when none comes)."""
        client = self.node.create_client(srv_type, name)
        wait_until(client.service_is_ready, timeout, what=f"service {name}")
        future = client.call_async(request)
        wait_until(future.done, timeout, what=f"the answer of {name}")
        return future.result()

    def lifecycle_state(self, node: str, timeout: float = 30.0) -> str:
        """The lifecycle state label of `node` ('unconfigured', 'inactive', 'active', 'finalized')."""
        from lifecycle_msgs.srv import GetState

        return self.call(GetState, f"/{node}/get_state", GetState.Request(), timeout).current_state.label

    def change_state(self, node: str, transition: str, timeout: float = 60.0) -> bool:
        """Ask `node` for a lifecycle transition by label, as a lifecycle manager does; True on success.

        Labels: 'configure', 'activate', 'deactivate', 'cleanup', 'shutdown' (`ros2 lifecycle set`'s).
        """
        from lifecycle_msgs.msg import Transition
        from lifecycle_msgs.srv import ChangeState

        request = ChangeState.Request(transition=Transition(label=transition))
        return self.call(ChangeState, f"/{node}/change_state", request, timeout).success
