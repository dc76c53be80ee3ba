"""Soak of the running stack: looped replay at 30 Hz, an intent every 2 s, a bad input every 5 s.

    .venv/bin/python benchmarks/bench_soak.py [--minutes 10] [--processes] [--out FILE.json]

A rendered 30-frame RGB-D recording (compass-render-scene, 30 Hz) is looped by compass-bag play; this
process publishes an intent every 2 s (cycling through four, one that nothing affords) and one bad input
every 5 s (rotating: empty, 100 KB and bidi intents, GetGrasp with timeout inf, a malformed
AffordanceCloud and ObjectCloudArray, colour in yuv422, depth in millimetres as 32FC1). It counts per
minute: colour frames seen, results answered (a GraspResult for a frame), frames rejected (ERROR
results from /compass/perception/rejected) and GetGrasp answers, and samples the stack's resident memory
(all its processes) every 5 s. Dropped = frames seen - answered - rejected (the stack keeps to the
latest frame, so most bad camera frames are superseded before perception sees them); the nodes' own
counts (rejected frames, refused intents and requests, lost messages) come from their last status
lines. Prints one line per minute and writes the JSON (commit, command, load) to --out.
The targets (issue 30): memory growth <= 1 MB/min after warm-up, results in every window.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import re
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from compass_bringup.paths import config_file
from compass_common.ros.node import BackgroundNode

from compass_common import topics

BIN = Path(sys.executable).parent
REPO = Path(__file__).resolve().parents[1]
INTENTS = ("store homemade jam", "put roses in water", "change the TV channel", "track my steps")


def stack_rss_mb(pid: int) -> dict[str, float]:
    """Resident memory (MB) of the stack: "total" and each process by its module or command name."""
    import psutil

    root = psutil.Process(pid)
    out = {}
    for p in [root, *root.children(recursive=True)]:
        cmd = p.cmdline()
        name = cmd[cmd.index("-m") + 1].rsplit(".", 1)[-1] if "-m" in cmd else Path(cmd[1] if len(cmd) > 1
                                                                                   else cmd[0]).name
        out[name] = round(p.memory_info().rss / 1e6, 1)
    out["total"] = round(sum(out.values()), 1)
    return out


class SoakClient(BackgroundNode):
    """Publishes intents and bad inputs; counts what comes back."""

    def __init__(self, domain_id: int):
        from compass_common.ros.conversions import cloud_to_msg
        from compass_common.ros.qos import LATCHED, RESULTS, SENSOR
        from sensor_msgs.msg import CameraInfo, Image
        from std_msgs.msg import String

        from compass_msgs.msg import AffordanceCloud, GraspResult, ObjectCloudArray
        from compass_msgs.srv import GetGrasp

        super().__init__("compass_soak_client", domain_id)
        self.counts = {"frames": 0, "answered": 0, "rejected": 0, "service_answers": 0}
        self._cloud_to_msg = cloud_to_msg
        self._types = {"Image": Image, "CameraInfo": CameraInfo, "String": String, "GetGrasp": GetGrasp,
                       "AffordanceCloud": AffordanceCloud, "ObjectCloudArray": ObjectCloudArray}
        self.node.create_subscription(Image, topics.COLOR_IMAGE, lambda _m: self._count("frames"), SENSOR)
        self.node.create_subscription(GraspResult, topics.GRASP_RESULT, self._on_result, RESULTS)
        self.intent = self.node.create_publisher(String, topics.INTENT, LATCHED)
        self.pubs = {
            "color": self.node.create_publisher(Image, topics.COLOR_IMAGE, RESULTS),
            "info": self.node.create_publisher(CameraInfo, topics.CAMERA_INFO, RESULTS),
            "depth": self.node.create_publisher(Image, topics.DEPTH_IMAGE, RESULTS),
            "affordance": self.node.create_publisher(AffordanceCloud, topics.AFFORDANCE, RESULTS),
            "objects": self.node.create_publisher(ObjectCloudArray, topics.OBJECTS, RESULTS),
        }
        self.service = self.node.create_client(GetGrasp, topics.GET_GRASP_SERVICE)
        self._futures: list = []

    def _count(self, key: str) -> None:
        self.counts[key] += 1

    def _on_result(self, msg) -> None:
        self._count("rejected" if "frame rejected" in msg.reason else "answered")

    def collect_service_answers(self) -> None:
        """Count the GetGrasp calls answered since the last call."""
        done = [f for f in self._futures if f.done()]
        self.counts["service_answers"] += len(done)
        self._futures = [f for f in self._futures if not f.done()]

    def bad_input(self, k: int) -> str:
        """Publish the k-th bad input (rotating kinds); returns its name."""
        from compass_common.camera import Intrinsics
        from compass_common.ros.conversions import array_to_image, intrinsics_to_camera_info

        t = self._types
        kind = ("empty_intent", "long_intent", "bidi_intent", "service_inf", "affordance_no_fields",
                "objects_bad_steps", "color_yuv422", "depth_mm_as_m")[k % 8]
        stamp = self.node.get_clock().now().to_msg()
        if kind == "empty_intent":
            self.intent.publish(t["String"](data="   "))
        elif kind == "long_intent":
            self.intent.publish(t["String"](data="cut " * 25000))
        elif kind == "bidi_intent":
            self.intent.publish(t["String"](data="cut \u202eslices\u202c \x1b[31m"))
        elif kind == "service_inf":
            self._futures.append(self.service.call_async(t["GetGrasp"].Request(intent=INTENTS[0],
                                                                                timeout_s=math.inf)))
        elif kind in ("affordance_no_fields", "objects_bad_steps"):
            from std_msgs.msg import Header

            from compass_msgs.msg import ObjectCloud

            h = Header(stamp=stamp, frame_id="camera_color_optical_frame")
            cloud = self._cloud_to_msg(h, np.zeros((16, 3), np.float32))
            if kind == "objects_bad_steps":
                cloud.row_step = 3
                self.pubs["objects"].publish(t["ObjectCloudArray"](
                    header=h, objects=[ObjectCloud(header=h, cloud=cloud)],
                    scene=self._cloud_to_msg(h, np.zeros((0, 3), np.float32))))
            else:
                self.pubs["affordance"].publish(t["AffordanceCloud"](header=h, intent=INTENTS[0], cloud=cloud,
                                                                     target_instance=0))
        else:
            intr = Intrinsics(300.0, 300.0, 159.5, 119.5, 320, 240)
            depth_m = np.full((240, 320), 0.7, np.float32)
            parts = {"info": intrinsics_to_camera_info(intr),
                     "depth": array_to_image(depth_m * (1000 if kind == "depth_mm_as_m" else 1), "32FC1"),
                     "color": array_to_image(np.zeros((240, 320, 3), np.uint8), "rgb8")}
            if kind == "color_yuv422":
                parts["color"].encoding = "yuv422"
            for name in ("info", "depth", "color"):
                parts[name].header.stamp = stamp
                parts[name].header.frame_id = "camera_color_optical_frame"
                self.pubs[name].publish(parts[name])
        return kind


def git_commit() -> str:
    out = subprocess.run(["git", "rev-parse", "HEAD"], cwd=REPO, capture_output=True, text=True)
    dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=REPO,
                           capture_output=True, text=True).stdout.strip()
    return out.stdout.strip() + (" (working tree modified)" if dirty else "")


def run(minutes: float, processes: bool, window_s: float = 60.0) -> dict:
    """Start the stack, soak it, return the figures."""
    work = Path(tempfile.mkdtemp(prefix="compass_soak_"))
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", ROS_DOMAIN_ID=str(71 + os.getpid() % 9),
               ROS_LOG_DIR=str(work / "log"), HF_HUB_OFFLINE="1",
               OMP_NUM_THREADS=os.environ.get("OMP_NUM_THREADS", "1"),
               FASTRTPS_DEFAULT_PROFILES_FILE=os.environ.get("FASTRTPS_DEFAULT_PROFILES_FILE")
               or str(config_file("fastdds_localhost.xml")))
    os.environ.update({k: env[k] for k in ("ROS_AUTOMATIC_DISCOVERY_RANGE", "FASTRTPS_DEFAULT_PROFILES_FILE")})
    bag = work / "scene"
    subprocess.run([str(BIN / "compass-render-scene"), "--out", str(bag), "--seed", "3", "--rate", "30",
                    "--frames-per-intent", "30", "--intent", INTENTS[0]], check=True, env=env,
                   stdout=subprocess.DEVNULL)
    log = open(work / "stack.log", "w")  # noqa: SIM115 - closed below
    stack = subprocess.Popen([str(BIN / "compass-stack"), *(["--processes"] if processes else [])], env=env,
                             stdout=log, stderr=subprocess.STDOUT)
    client = SoakClient(int(env["ROS_DOMAIN_ID"]))
    player = None
    windows: list[dict] = []
    rss: list[tuple[float, float]] = []
    rss_per_process: list = []
    try:
        deadline = time.monotonic() + 300
        while not all(f"{n} ready" in (work / "stack.log").read_text()
                      for n in ("perception_node", "compassnet_node", "grasp_node")):
            if time.monotonic() > deadline or stack.poll() is not None:
                raise RuntimeError(f"the stack did not start; see {work / 'stack.log'}")
            time.sleep(0.2)
        client.intent.publish(client._types["String"](data=INTENTS[0]))
        player = subprocess.Popen([str(BIN / "compass-bag"), "play", str(bag), "--loop", "--topics",
                                   topics.COLOR_IMAGE, topics.CAMERA_INFO, topics.DEPTH_IMAGE], env=env,
                                  stdout=subprocess.DEVNULL)
        t0 = time.monotonic()
        next_intent, next_bad, next_rss, window_end = t0 + 2, t0 + 5, t0, t0 + window_s
        k_intent = k_bad = 0
        last = dict(client.counts)
        bad_kinds: dict[str, int] = {}

        def close_window(last: dict) -> dict:
            """Record and print the window since `last` (counts then); returns the counts now."""
            client.collect_service_answers()
            counts = dict(client.counts)
            delta = {k: counts[k] - last[k] for k in counts}
            delta["dropped"] = max(0, delta["frames"] - delta["answered"] - delta["rejected"])
            windows.append({"minute": len(windows) + 1, **delta, "seconds": round(time.monotonic() - t0, 1),
                            "rss_mb": round(rss[-1][1], 1)})
            print(f"minute {len(windows)}: frames {delta['frames']}, answered {delta['answered']}, "
                  f"rejected {delta['rejected']}, dropped {delta['dropped']}, GetGrasp answers "
                  f"{delta['service_answers']}, RSS {rss[-1][1]:.1f} MB", flush=True)
            return counts

        while time.monotonic() - t0 < minutes * 60:
            now = time.monotonic()
            if now >= next_intent:
                k_intent += 1
                client.intent.publish(client._types["String"](data=INTENTS[k_intent % len(INTENTS)]))
                next_intent += 2.0
            if now >= next_bad:
                kind = client.bad_input(k_bad)
                bad_kinds[kind] = bad_kinds.get(kind, 0) + 1
                k_bad += 1
                next_bad += 5.0
            if now >= next_rss:
                per_process = stack_rss_mb(stack.pid)
                rss.append((now - t0, per_process["total"]))
                rss_per_process.append([round(now - t0, 1), per_process])
                next_rss += 5.0
            if now >= window_end:
                last = close_window(last)
                window_end += window_s
            if stack.poll() is not None:
                raise RuntimeError(f"the stack exited with {stack.returncode}; see {work / 'stack.log'}")
            time.sleep(0.05)
        if time.monotonic() > window_end - window_s / 2:  # the last, partial window is over half a window long
            close_window(last)
    finally:
        if player is not None:
            player.send_signal(signal.SIGINT)
            player.wait(10)
        client.close()
        t_stop = time.monotonic()
        stack.send_signal(signal.SIGTERM)
        try:
            code = stack.wait(30)
        except subprocess.TimeoutExpired:
            stack.kill()
            code = "killed after 30 s"
        stop_s = time.monotonic() - t_stop
        log.close()
    text = (work / "stack.log").read_text(errors="replace")
    node_status = {name: (re.findall(pattern, text) or [""])[-1] for name, pattern in (
        ("perception_node", r"\[perception_node\]: (frames: received .*)"),
        ("compassnet_node", r"\[compassnet_node\]: (inputs: objects .*)"),
        ("grasp_node", r"\[grasp_node\]: (clouds: received .*)"))}
    t, m = np.array(rss).T
    warm = t >= min(120.0, t[-1] / 5)  # after two minutes (or the first fifth of a shorter run)
    slope = float(np.polyfit(t[warm], m[warm], 1)[0]) * 60 if warm.sum() >= 3 else float("nan")
    totals = {k: sum(w[k] for w in windows) for k in ("frames", "answered", "rejected", "dropped", "service_answers")}
    return {
        "minutes": minutes, "mode": "processes" if processes else "one process",
        "intent_period_s": 2.0, "bad_input_period_s": 5.0, "bad_inputs_sent": bad_kinds,
        "totals": totals, "windows": windows,
        "every_window_answered": bool(windows) and all(w["answered"] > 0 for w in windows),
        "rss_mb": {"first": round(float(m[0]), 1), "last": round(float(m[-1]), 1), "max": round(float(m.max()), 1),
                   "slope_mb_per_min_after_warmup": round(slope, 3),
                   "samples_per_process": rss_per_process},
        "stack_exit": {"code": code, "seconds_after_sigterm": round(stop_s, 2)},
        "last_status_lines": node_status,
        "stack_log": str(work / "stack.log"),
    }


def main() -> int:
    """Run the soak, print the per-minute lines and the summary, write the JSON."""
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--minutes", type=float, default=10.0, help="soak duration (default 10)")
    p.add_argument("--processes", action="store_true", help="compass-stack --processes (one process a node)")
    p.add_argument("--out", type=Path, help="write the figures as JSON here")
    args = p.parse_args()
    load_before = os.getloadavg()[0]
    figures = run(args.minutes, args.processes)
    figures.update(commit=git_commit(), command=" ".join([Path(sys.executable).name, *sys.argv]),
                   machine=f"{platform.machine()}, {os.cpu_count()} CPUs",
                   load_average_1min={"before": round(load_before, 2), "after": round(os.getloadavg()[0], 2)})
    r = figures["rss_mb"]
    print(f"total: {figures['totals']}; results in every window: {figures['every_window_answered']}; RSS "
          f"{r['first']} -> {r['last']} MB (max {r['max']}), {r['slope_mb_per_min_after_warmup']} MB/min after "
          f"warm-up; stack exit {figures['stack_exit']}")
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps(figures, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
