"""Grasps executed in physics: N compass-sim-grasp trials, figures printed and stored with provenance.

    .venv/bin/python benchmarks/bench_sim_grasp.py --trials 100 --out benchmarks/results/sim_grasp_procedural.json
    .venv/bin/python benchmarks/bench_sim_grasp.py --trials 100 --objects MESHES \
        --out benchmarks/results/sim_grasp_real.json

Runs compass-sim-grasp's trials (procedural test_seen compositions, or objects drawn from a folder of
meshes / URDFs annotated by benchmark/real_objects.json) and writes its results document (commit,
command, checkpoint hash, machine load, per-method metrics per category and affordance, every trial)
with the wall time and the number of distinct objects the trials asked for. Targets:
procedural intent success >= 80%; real meshes (>= 100 trials, >= 30 objects) intent success >= 70% and
grasp success given the right object >= 85%; one trial <= 10 s.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

from compass_bringup.sim.cli import build_parser, print_summary, run


def main(argv: list[str] | None = None) -> int:
    """Entry point."""
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--trials", type=int, default=100, help="trials (default 100)")
    p.add_argument("--seed", type=int, default=0, help="first scene seed (default 0)")
    p.add_argument("--objects", type=Path, help="folder of real objects (default: procedural scenes)")
    p.add_argument("--out", type=Path, required=True, help="results JSON to write")
    p.add_argument("--pictures", type=Path, help="folder for the failure pictures (default: none written)")
    args = p.parse_args(argv)
    sim_args = ["--trials", str(args.trials), "--seed", str(args.seed), "--quiet"]
    if args.objects:
        sim_args += ["--objects", str(args.objects)]
    sim_args += ["--out", str(args.pictures)] if args.pictures else ["--no-pictures", "--out", str(args.out.parent)]
    t0 = time.perf_counter()
    doc = run(build_parser().parse_args(sim_args))
    doc["command"] = "python benchmarks/bench_sim_grasp.py " + " ".join(sys.argv[1:] if argv is None else argv)
    doc["wall_s"] = round(time.perf_counter() - t0, 1)
    doc["load_average_at_end"] = [round(v, 2) for v in os.getloadavg()]
    doc["distinct_intended_objects"] = len({(t["intended_name"] if doc["scenes"] == "folder" else t["id"])
                                            for t in doc["trials_detail"]})
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(doc, indent=1) + "\n")
    print_summary(doc)
    print(f"distinct intended objects: {doc['distinct_intended_objects']}; wall {doc['wall_s']} s; "
          f"written {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
