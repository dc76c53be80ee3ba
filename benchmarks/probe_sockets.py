"""What a Compass node binds under each DDS configuration, and why (psutil on /proc/net).

    .venv/bin/python benchmarks/record.py --out benchmarks/results/sockets.json --written /tmp/sockets.json \
        -- .venv/bin/python benchmarks/probe_sockets.py --out /tmp/sockets.json

Starts grasp_node (the lightest node; every Compass process starts rclpy the same way) three times, lists
every socket it has bound once it is ready and says which are outside loopback:
- LOCALHOST: ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST and no Fast DDS profile, as a user starts a node; the
  node applies the project's profile itself (compass_common.ros.dds) and logs it.
- SYSTEM_DEFAULT: the project's profile named in FASTRTPS_DEFAULT_PROFILES_FILE, range SYSTEM_DEFAULT.
- LOCALHOST_own_profile: LOCALHOST with a copy of the same profile given as the user's own, which the node
  never overrides: rmw_fastrtps's LOCALHOST mode as it is, with the UDP transport it appends.
With --demo it also runs compass-demo (LOCALHOST, no profile: compass-stack --processes, compass-bag play,
the demo's own client) and lists every socket any of its processes bound, sampled twice a second.
"""

from __future__ import annotations

import argparse
import ipaddress
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import psutil
from compass_bringup.paths import config_file

CASES = ("LOCALHOST", "SYSTEM_DEFAULT", "LOCALHOST_own_profile")


def environment(case: str, domain: int, folder: Path) -> dict[str, str]:
    """The node's environment for `case` (module docstring)."""
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_LOG_DIR=str(folder),
               ROS_AUTOMATIC_DISCOVERY_RANGE=case.split("_own")[0])
    for key in ("FASTRTPS_DEFAULT_PROFILES_FILE", "ROS_LOCALHOST_ONLY", "ROS_STATIC_PEERS"):
        env.pop(key, None)
    if case == "SYSTEM_DEFAULT":
        env["FASTRTPS_DEFAULT_PROFILES_FILE"] = str(config_file("fastdds_localhost.xml"))
    elif case == "LOCALHOST_own_profile":
        own = folder / "my_profile.xml"
        shutil.copy(config_file("fastdds_localhost.xml"), own)
        env["FASTRTPS_DEFAULT_PROFILES_FILE"] = str(own)
    return env


def bound(case: str, domain: int) -> dict:
    """Sockets of a grasp_node started under `case` (after 'ready' and 3 s of discovery), and its DDS log line."""
    folder = Path(tempfile.mkdtemp(prefix="compass_sockets_"))
    log = folder / "node.log"
    with open(log, "w") as out:
        proc = subprocess.Popen([sys.executable, "-m", "compass_grasp.ros.grasp_node"], cwd=folder,
                                env=environment(case, domain, folder), stdout=out, stderr=subprocess.STDOUT)
    try:
        deadline = time.monotonic() + 120
        while "grasp_node ready" not in log.read_text():
            if time.monotonic() > deadline or proc.poll() is not None:
                raise RuntimeError(f"grasp_node did not start: {log.read_text()[-2000:]}")
            time.sleep(0.2)
        time.sleep(3.0)  # participants open their send sockets as they announce themselves
        sockets = []
        for conn in psutil.Process(proc.pid).net_connections(kind="inet"):
            sockets.append({"type": "udp" if conn.type == 2 else "tcp", "address": conn.laddr.ip,
                            "port": conn.laddr.port, "loopback": ipaddress.ip_address(conn.laddr.ip).is_loopback})
        dds = [line.split("]: ", 1)[-1] for line in log.read_text().splitlines() if "[compass_dds]" in line]
        return {"sockets": sorted(sockets, key=lambda s: (s["address"], s["port"])),
                "outside_loopback": [s for s in sockets if not s["loopback"]], "dds_log": dds}
    finally:
        proc.terminate()
        proc.wait(30)
        shutil.rmtree(folder, ignore_errors=True)


def _sockets(proc: psutil.Process) -> set[tuple[str, str, int]]:
    try:
        return {("udp" if c.type == 2 else "tcp", c.laddr.ip, c.laddr.port) for c in proc.net_connections(kind="inet")}
    except psutil.Error:  # ended between listing and reading
        return set()


def demo(domain: int) -> dict:
    """Every socket each process of a compass-demo run bound (LOCALHOST, no profile), sampled every 0.5 s."""
    folder = Path(tempfile.mkdtemp(prefix="compass_sockets_demo_"))
    env = environment("LOCALHOST", domain, folder)
    seen: dict[str, set] = {}
    with open(folder / "demo.log", "w") as out:
        proc = subprocess.Popen([sys.executable, "-m", "compass_bringup.ros.demo", "--out", str(folder / "out")],
                                cwd=Path(__file__).resolve().parents[1], env=env, stdout=out, stderr=subprocess.STDOUT)
    root = psutil.Process(proc.pid)
    while proc.poll() is None:
        for member in [root, *root.children(recursive=True)]:
            try:
                name = " ".join(Path(a).name for a in member.cmdline()[1:3])
            except psutil.Error:
                continue
            seen.setdefault(name, set()).update(_sockets(member))
        time.sleep(0.5)
    text = (folder / "demo.log").read_text()
    shutil.rmtree(folder, ignore_errors=True)
    processes = {name: [{"type": kind, "address": address, "port": port} for kind, address, port in sorted(sockets)]
                 for name, sockets in seen.items() if sockets}
    return {"exit_code": proc.returncode, "processes": processes,
            "outside_loopback": {name: [s for s in sockets if not ipaddress.ip_address(s["address"]).is_loopback]
                                 for name, sockets in processes.items()},
            "dds_log_lines": text.count("[compass_dds]: loopback only")}


def main() -> int:
    """Print each case's sockets outside loopback; write the JSON."""
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--out", type=Path, help="write the result as JSON here")
    p.add_argument("--domain", type=int, default=77, help="first ROS_DOMAIN_ID (one per case)")
    p.add_argument("--demo", action="store_true", help="also run compass-demo and list what its processes bind")
    args = p.parse_args()
    result = {"interfaces": {n: [a.address for a in addrs if a.family.name == "AF_INET"]
                             for n, addrs in psutil.net_if_addrs().items()}, "cases": {}}
    for k, case in enumerate(CASES):
        probe = result["cases"][case] = bound(case, args.domain + k)
        print(f"{case}: {len(probe['sockets'])} sockets, outside loopback: "
              + (", ".join(f"{s['type']} {s['address']}:{s['port']}" for s in probe["outside_loopback"]) or "none"))
    if args.demo:
        run = result["demo"] = demo(args.domain + len(CASES))
        print(f"compass-demo (exit {run['exit_code']}): {len(run['processes'])} processes with sockets, outside "
              f"loopback: {sum(len(v) for v in run['outside_loopback'].values()) or 'none'}")
    if args.out:
        args.out.write_text(json.dumps(result, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
