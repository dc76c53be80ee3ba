"""Grasp planning speed: sample, check and rank N candidates on one object among four on a table.

The scene is compass_grasp.synthetic.four_object_scene (mug, box, cylinder, knife; 2048 points each by
default, plus table points), the whole scene cloud is the collision cloud, and the target's affordance
is 1 on one part and 0.05 elsewhere. One timed call is a full plan_grasps: normals, contact pairs,
collision checks of every candidate, confidence, affordance at the grasp, ranking and NMS (the support
plane is estimated from the scene each call, as the node does). Figures: wall-clock latency p50 / p95 /
max per target and overall, the process's CPU time per call (the machine is shared: under load the wall
time includes waiting for a core), and candidates per second (candidates checked / wall time).

    OMP_NUM_THREADS=1 .venv/bin/python benchmarks/bench_grasp.py [--repeats 20] [--candidates 500] [--json]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time

import numpy as np
from compass_grasp.antipodal import AntipodalConfig
from compass_grasp.planner import GraspConfig, make_backend, plan_grasps
from compass_grasp.synthetic import four_object_scene
from tqdm import tqdm

AFFORDED_PART = {"mug": "handle", "box": "body", "cylinder": "body", "knife": "handle"}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeats", type=int, default=20, help="timed calls per target object (default 20)")
    parser.add_argument("--warmup", type=int, default=2, help="untimed calls first (default 2)")
    parser.add_argument("--candidates", type=int, default=500, help="candidates sampled and checked (default 500)")
    parser.add_argument("--points", type=int, default=2048, help="points per object (default 2048)")
    parser.add_argument("--scenes", type=int, default=2, help="scene layouts (seeds), repeats are split over them")
    parser.add_argument("--json", action="store_true", help="print one JSON object instead of the table")
    args = parser.parse_args()
    if args.repeats < 1 or args.candidates < 1 or args.points < 16 or args.scenes < 1:
        parser.error("--repeats, --candidates, --scenes must be >= 1 and --points >= 16")

    scenes = [four_object_scene(args.points, seed=s) for s in range(args.scenes)]
    per_target: dict[str, list[float]] = {}
    per_target_cpu: dict[str, list[float]] = {}
    candidates = statuses = 0
    total_checked = 0
    total_time = 0.0
    jobs = [(s, t, r) for t in range(4) for r in range(args.repeats) for s in [r % args.scenes]]
    for s, t, r in tqdm(jobs, desc="plan_grasps", disable=args.json):
        scene = scenes[s]
        obj = scene.objects[t]
        aff = np.zeros(len(scene.points))
        aff[scene.instance == t] = np.where(obj.part_mask(AFFORDED_PART[obj.name]), 1.0, 0.05)
        config = GraspConfig(antipodal=AntipodalConfig(num_candidates=args.candidates, seed=r))
        backend = make_backend(config)
        for _ in range(args.warmup if r == 0 else 0):
            plan_grasps(scene.points, aff, scene.instance, t, scene.scene_points, config, backend=backend)
        start, start_cpu = time.perf_counter(), time.process_time()
        decision = plan_grasps(scene.points, aff, scene.instance, t, scene.scene_points, config, backend=backend)
        elapsed = time.perf_counter() - start
        per_target.setdefault(obj.name, []).append(elapsed)
        # CPU time of this process: what the call costs when the shared machine's other jobs take turns.
        per_target_cpu.setdefault(obj.name, []).append(time.process_time() - start_cpu)
        checked = int(decision.stats.get("candidates", 0))
        total_checked += checked
        total_time += elapsed
        candidates += checked
        statuses += decision.status == "ok"

    def summary(times: list[float]) -> dict[str, float]:
        ms = np.asarray(times) * 1000
        return {"p50_ms": float(np.percentile(ms, 50)), "p95_ms": float(np.percentile(ms, 95)),
                "max_ms": float(ms.max()), "n": int(ms.size)}

    all_times = [t for v in per_target.values() for t in v]
    report = {
        "machine": f"{platform.machine()}, {os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.2f}",
        "omp_num_threads": os.environ.get("OMP_NUM_THREADS", "unset"),
        "points_per_object": args.points,
        "scene_points": int(len(scenes[0].scene_points)),
        "candidates_per_call": args.candidates,
        "per_target": {name: summary(v) for name, v in per_target.items()},
        "overall": summary(all_times),
        "per_target_cpu": {name: summary(v) for name, v in per_target_cpu.items()},
        "overall_cpu": summary([t for v in per_target_cpu.values() for t in v]),
        "candidates_per_second": total_checked / total_time,
        "ok_share": statuses / len(all_times),
        "target_p50_ms": 100.0,
    }
    if args.json:
        print(json.dumps(report, indent=2))
        return
    print(f"machine: {report['machine']}, OMP_NUM_THREADS={report['omp_num_threads']}")
    print(f"scene: 4 objects x {args.points} points + table = {report['scene_points']} scene points; "
          f"{args.candidates} candidates per call")
    print(f"{'target':<10} {'p50 ms':>8} {'p95 ms':>8} {'max ms':>8} {'cpu p50':>8} {'cpu p95':>8} {'calls':>6}")
    rows = [*report["per_target"].items(), ("overall", report["overall"])]
    cpu = {**report["per_target_cpu"], "overall": report["overall_cpu"]}
    for name, s in rows:
        c = cpu[name]
        print(f"{name:<10} {s['p50_ms']:8.1f} {s['p95_ms']:8.1f} {s['max_ms']:8.1f} {c['p50_ms']:8.1f} "
              f"{c['p95_ms']:8.1f} {s['n']:6d}")
    o = report["overall"]
    print(f"candidates per second: {report['candidates_per_second']:.0f}; status ok in "
          f"{report['ok_share'] * 100:.0f}% of calls; target p50 <= 100 ms: "
          f"{'met' if o['p50_ms'] <= 100 else 'NOT met'}")


if __name__ == "__main__":
    main()
