"""compass-stack --processes stops its three nodes on Ctrl-C even when started with SIGINT ignored."""

import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

from ros_harness import wait_until

BIN = Path(sys.executable).parent

NODES = ("perception_node", "compassnet_node", "grasp_node")


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    try:  # a zombie (exited, not yet reaped by its parent) counts as gone
        return Path(f"/proc/{pid}/stat").read_text().split(") ")[1][0] != "Z"
    except (FileNotFoundError, IndexError):
        return False


def test_sigint_stops_every_node_process(ros_env, tmp_path):
    """A shell's background job inherits SIGINT as ignored; the stack must still stop all its nodes."""
    log = tmp_path / "stack.log"
    with open(log, "w") as out:
        stack = subprocess.Popen([str(BIN / "compass-stack"), "--processes"], env=ros_env, stdout=out,
                                 stderr=subprocess.STDOUT,
                                 preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_IGN))
    try:
        wait_until(lambda: all(f"{n} ready" in log.read_text() for n in NODES), 120,
                   what=f"three nodes ready ({log})")
        pids = [int(p) for p in re.search(r"3 processes \((\d+), (\d+), (\d+)\)", log.read_text()).groups()]
        assert all(_alive(p) for p in pids)
        t0 = time.monotonic()
        stack.send_signal(signal.SIGINT)
        assert stack.wait(40) == 0, log.read_text()
        wait_until(lambda: not any(_alive(p) for p in pids), 10, what="node processes gone")
        assert time.monotonic() - t0 < 40
    finally:
        if stack.poll() is None:
            stack.kill()
