"""What a Compass node binds, per discovery range, with the project's Fast DDS profile (psutil on /proc/net).

    .venv/bin/python benchmarks/probe_sockets.py [--out benchmarks/results/sockets.json]

Starts grasp_node (the lightest node; every node gets the same participant) once with
ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT and once with LOCALHOST, lists every socket it has bound
once it is ready, and says which are outside loopback.
"""

from __future__ import annotations

import argparse
import ipaddress
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import psutil
from compass_bringup.paths import config_file

REPO = Path(__file__).resolve().parents[1]


def bound(discovery_range: str, domain: int) -> list[dict]:
    """Sockets of a grasp_node started with `discovery_range` (after 'ready' and 3 s of discovery)."""
    log = Path(tempfile.mkdtemp(prefix="compass_sockets_")) / "node.log"
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE=discovery_range, ROS_DOMAIN_ID=str(domain),
               ROS_LOG_DIR=str(log.parent), FASTRTPS_DEFAULT_PROFILES_FILE=str(config_file("fastdds_localhost.xml")))
    with open(log, "w") as out:
        proc = subprocess.Popen([sys.executable, "-m", "compass_grasp.ros.grasp_node"], env=env, stdout=out,
                                stderr=subprocess.STDOUT)
    try:
        deadline = time.monotonic() + 120
        while "grasp_node ready" not in log.read_text():
            if time.monotonic() > deadline or proc.poll() is not None:
                raise RuntimeError(f"grasp_node did not start: {log.read_text()[-2000:]}")
            time.sleep(0.2)
        time.sleep(3.0)  # participants open their discovery sockets at start; let announcements go out
        sockets = []
        for conn in psutil.Process(proc.pid).net_connections(kind="inet"):
            ip = ipaddress.ip_address(conn.laddr.ip)
            sockets.append({"type": "udp" if conn.type == 2 else "tcp", "address": conn.laddr.ip,
                            "port": conn.laddr.port, "loopback": ip.is_loopback or ip.is_multicast})
        return sorted(sockets, key=lambda s: (s["address"], s["port"]))
    finally:
        proc.terminate()
        proc.wait(30)


def main() -> int:
    """Print each range's sockets; write the JSON."""
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--out", type=Path, help="write the result as JSON here")
    args = p.parse_args()
    commit = subprocess.run(["git", "rev-parse", "HEAD"], cwd=REPO, capture_output=True, text=True).stdout.strip()
    result = {"commit": commit, "command": " ".join([Path(sys.executable).name, *sys.argv]),
              "machine": f"{platform.machine()}, {os.cpu_count()} CPUs, interfaces "
                         + ", ".join(f"{n} {a.address}" for n, addrs in psutil.net_if_addrs().items()
                                     for a in addrs if a.family.name == "AF_INET"),
              "load_average_1min": round(os.getloadavg()[0], 2), "ranges": {}}
    for k, discovery_range in enumerate(("SYSTEM_DEFAULT", "LOCALHOST")):
        sockets = bound(discovery_range, 77 + k)
        outside = [s for s in sockets if not s["loopback"]]
        result["ranges"][discovery_range] = {"sockets": sockets, "outside_loopback": outside}
        print(f"{discovery_range}: {len(sockets)} sockets, outside loopback: "
              + (", ".join(f"{s['type']} {s['address']}:{s['port']}" for s in outside) or "none"))
    if args.out:
        args.out.write_text(json.dumps(result, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
