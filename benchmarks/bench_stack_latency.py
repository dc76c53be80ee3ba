"""End-to-end latency of compass-stack on a replayed 30-frame recording, at 5 Hz and 30 Hz, per stage.

    .venv/bin/python benchmarks/bench_stack_latency.py [--checkpoint DIR] [--soak 300] [--json]

The stack runs in its own process (geometric segmenter, sensor depth, CPU). A rendered recording of one
intent is played with compass-bag at 5 Hz and at 30 Hz (the same bag at rate 6). This process receives
the image and every stage's output keyed by the image stamp, so each stage's share is measured on the
same clock: perception (image -> /compass/objects), CompassNet (objects -> /compass/affordance), grasp
(affordance -> /compass/grasp_result). Frames without a result were dropped by the stack (it keeps to
the latest frame). With --soak S, the bag is looped for S seconds and the stack's resident memory is
sampled every second (flat memory = no queue growth or leak).
"""

from __future__ import annotations

import argparse
import json
import os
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
STAGES = ("perception", "compassnet", "grasp", "end_to_end")


def _stamp(msg) -> int:
    return msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec


class Probe(BackgroundNode):
    """Receipt times (monotonic) per image stamp for the image and each stage's output."""

    def __init__(self, domain_id: int):
        from compass_common.ros.qos import RESULTS, SENSOR
        from sensor_msgs.msg import Image

        from compass_msgs.msg import AffordanceCloud, GraspResult, ObjectCloudArray

        super().__init__("compass_latency_probe", domain_id)
        self.seen: dict[str, dict[int, float]] = {k: {} for k in ("image", "objects", "affordance", "result")}
        for key, msg_type, topic, qos in (("image", Image, topics.COLOR_IMAGE, SENSOR),
                                          ("objects", ObjectCloudArray, topics.OBJECTS, RESULTS),
                                          ("affordance", AffordanceCloud, topics.AFFORDANCE, RESULTS),
                                          ("result", GraspResult, topics.GRASP_RESULT, RESULTS)):
            self.node.create_subscription(msg_type, topic, self._recorder(key), qos)

    def _recorder(self, key: str):
        return lambda msg: self.seen[key].setdefault(_stamp(msg), time.monotonic())

    def reset(self) -> None:
        """Forget what was received."""
        for d in self.seen.values():
            d.clear()

    def stage_ms(self) -> dict[str, list[float]]:
        """Per-stage latencies (ms) of every frame that made it through the whole stack."""
        s = self.seen
        out = {k: [] for k in STAGES}
        for stamp, t_img in s["image"].items():
            if stamp in s["result"] and stamp in s["objects"] and stamp in s["affordance"]:
                out["perception"].append((s["objects"][stamp] - t_img) * 1e3)
                out["compassnet"].append((s["affordance"][stamp] - s["objects"][stamp]) * 1e3)
                out["grasp"].append((s["result"][stamp] - s["affordance"][stamp]) * 1e3)
                out["end_to_end"].append((s["result"][stamp] - t_img) * 1e3)
        return out


def _rss_mb(pid: int) -> float:
    import psutil

    proc = psutil.Process(pid)
    return sum(p.memory_info().rss for p in [proc, *proc.children(recursive=True)]) / 2**20


def run(checkpoint: str | None, soak: float, mode: str = "stack") -> dict:
    """Render, start the stack, replay at both rates (and soak), return the figures.

    mode "stack" runs compass-stack (one process); "processes" runs compass-stack --processes (each node
    in a process of its own, no shared interpreter lock between the stages).
    """
    work = Path(tempfile.mkdtemp(prefix="compass_latency_"))
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", ROS_DOMAIN_ID=str(60 + os.getpid() % 30),
               ROS_LOG_DIR=str(work / "log"), HF_HUB_OFFLINE="1",
               OMP_NUM_THREADS=os.environ.get("OMP_NUM_THREADS", "1"))
    if not env.get("FASTRTPS_DEFAULT_PROFILES_FILE"):
        env["FASTRTPS_DEFAULT_PROFILES_FILE"] = str(config_file("fastdds_localhost.xml"))
    bags = {}
    for hz, start in ((5, 1.7e9), (30, 1.8e9)):  # distinct stamps: a late result of one run is not the other's
        bags[hz] = work / f"scene_{hz}hz"
        subprocess.run([str(BIN / "compass-render-scene"), "--out", str(bags[hz]), "--seed", "0",
                        "--frames-per-intent", "30", "--start-stamp", str(start),
                        "--intent", "Where is the part that would let me hold some soup?"], check=True, env=env,
                       stdout=subprocess.DEVNULL)
    params = config_file("stack.yaml")
    if checkpoint:
        import yaml

        doc = yaml.safe_load(params.read_text())
        doc["compassnet_node"]["ros__parameters"]["checkpoint"] = checkpoint
        params = work / "stack.yaml"
        params.write_text(yaml.safe_dump(doc))
    log = open(work / "stack.log", "w")  # noqa: SIM115 - closed below
    cmd = [str(BIN / "compass-stack"), "--params", str(params)] + (["--processes"] if mode == "processes" else [])
    ready = [f"{node} ready" for node in ("perception_node", "compassnet_node", "grasp_node")]
    procs = [subprocess.Popen(cmd, env=env, stdout=log, stderr=subprocess.STDOUT)]
    probe = Probe(int(env["ROS_DOMAIN_ID"]))
    figures: dict = {"frames": 30, "mode": mode, "load_average_1min": round(os.getloadavg()[0], 2), "rates": {}}
    try:
        deadline = time.monotonic() + 180
        while not all(r in (work / "stack.log").read_text() for r in ready):
            if time.monotonic() > deadline or any(p.poll() is not None for p in procs):
                raise RuntimeError(f"the stack did not start; see {work / 'stack.log'}")
            time.sleep(0.1)
        for hz, rate in ((5, 1.0), (30, 6.0)):
            probe.reset()
            # the probe listens to the colour images too: wait for it as well as the stack (else a 1 s replay
            # can be over before this process's subscription has matched the new player)
            subprocess.run([str(BIN / "compass-bag"), "play", str(bags[hz]), "--rate", str(rate),
                            "--min-subscribers", f"{topics.COLOR_IMAGE}=2"], check=True,
                           env=env, stdout=subprocess.DEVNULL)
            time.sleep(3.0)  # let the last frame in flight finish (not a discovery wait)
            stages = probe.stage_ms()
            received = len(probe.seen["image"])
            figures["rates"][f"{hz}Hz"] = {
                "images_received": received, "results": len(stages["end_to_end"]),
                "dropped": received - len(stages["end_to_end"]),
                **{f"{k}_p50_ms": round(float(np.percentile(v, 50)), 1) for k, v in stages.items() if v},
                **{f"{k}_p95_ms": round(float(np.percentile(v, 95)), 1) for k, v in stages.items() if v},
            }
        if soak > 0:
            player = subprocess.Popen([str(BIN / "compass-bag"), "play", str(bags[30]), "--rate", "6", "--loop"],
                                      env=env, stdout=subprocess.DEVNULL)
            samples, t0 = [], time.monotonic()
            while time.monotonic() - t0 < soak:
                samples.append((time.monotonic() - t0, _rss_mb(procs[0].pid)))
                time.sleep(1.0)
            player.terminate()
            player.wait(10)
            t, m = np.array(samples).T
            first, last = m[: max(1, len(m) // 10)].mean(), m[-max(1, len(m) // 10):].mean()
            slope = float(np.polyfit(t[len(t) // 5:], m[len(m) // 5:], 1)[0]) * 60 if len(t) > 10 else 0.0
            figures["soak"] = {"seconds": soak, "rss_first_mb": round(float(first), 1),
                               "rss_last_mb": round(float(last), 1), "rss_max_mb": round(float(m.max()), 1),
                               "slope_mb_per_min_after_warmup": round(slope, 2)}
    finally:
        probe.close()
        for p in procs:
            p.send_signal(signal.SIGINT)
            p.wait(30)
        log.close()
    return figures


def main() -> int:
    """Print the figures (a table, or JSON)."""
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--checkpoint", help="CompassNet checkpoint (default: the shipped one)")
    p.add_argument("--soak", type=float, default=0.0, help="seconds of looped 30 Hz replay for the memory check")
    p.add_argument("--mode", choices=["stack", "processes", "both"], default="both",
                   help="compass-stack (one process), compass-stack --processes, or both one after the other")
    p.add_argument("--json", action="store_true")
    args = p.parse_args()
    modes = ["stack", "processes"] if args.mode == "both" else [args.mode]
    runs = [run(args.checkpoint, args.soak if m == modes[0] else 0.0, m) for m in modes]
    if args.json:
        print(json.dumps(runs, indent=2))
        return 0
    for figures in runs:
        report(figures)
    return 0


def report(figures: dict) -> None:
    """Print one run's figures as a table."""
    print(f"mode {figures['mode']} (load average {figures['load_average_1min']} at start)")
    for rate, f in figures["rates"].items():
        print(f"{rate}: {f['images_received']} frames, {f['results']} results, {f['dropped']} dropped")
        for stage in STAGES:
            if f"{stage}_p50_ms" in f:
                print(f"   {stage:<11} p50 {f[f'{stage}_p50_ms']:7.1f} ms   p95 {f[f'{stage}_p95_ms']:7.1f} ms")
    if "soak" in figures:
        s = figures["soak"]
        print(f"soak {s['seconds']:.0f} s at 30 Hz: RSS {s['rss_first_mb']} -> {s['rss_last_mb']} MB "
              f"(max {s['rss_max_mb']}), slope after warm-up {s['slope_mb_per_min_after_warmup']} MB/min")


if __name__ == "__main__":
    sys.exit(main())
