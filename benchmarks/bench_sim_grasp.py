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

With --sweep NAME=V1,V2,... the same trials run once per value of one grasp-node setting (NAME as in
config/grasp_node.yaml below `ros__parameters`, e.g. antipodal.rim_hand_tilt_deg), on top of
config/stack.yaml, and the document holds each value's figures: how a setting is chosen on validation
seeds (never the stored ones), e.g.

    .venv/bin/python benchmarks/bench_sim_grasp.py --trials 40 --seed 5000 --objects MESHES --categories plate \
        --sweep antipodal.rim_hand_tilt_deg=0,15,20,25,30,35 --out benchmarks/results/sim_grasp_plates_tilt.json
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

import yaml
from compass_bringup.sim.cli import DEFAULT_PARAMS, build_parser, print_summary, run


def swept_params(base: Path, name: str, value: float, folder: Path) -> Path:
    """A copy of the stack parameter file `base` with grasp_node setting `name` set to `value`."""
    doc = yaml.safe_load(base.read_text()) or {}
    node = doc.setdefault("grasp_node", {}).setdefault("ros__parameters", {})
    *groups, leaf = name.split(".")
    for group in groups:
        node = node.setdefault(group, {})
    node[leaf] = value
    out = folder / f"params_{name}_{value}.yaml"
    out.write_text(yaml.safe_dump(doc, sort_keys=False))
    return out


def parse_sweep(text: str) -> tuple[str, list[float]]:
    """NAME=V1,V2,... -> (NAME, [V1, V2, ...]); ValueError for anything else."""
    name, sep, values = text.partition("=")
    try:
        numbers = [float(v) for v in values.split(",")]
    except ValueError:
        numbers = []
    if not sep or not name or not numbers:
        raise ValueError(f"--sweep wants NAME=V1,V2,... (numbers), got {text!r}")
    return name, numbers


def main(argv: list[str] | None = None) -> int:
    """Entry point."""
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--trials", type=int, default=100, help="trials (default 100)")
    p.add_argument("--seed", type=int, default=0, help="first scene seed (default 0)")
    p.add_argument("--objects", type=Path, help="folder of real objects (default: procedural scenes)")
    p.add_argument("--out", type=Path, required=True, help="results JSON to write")
    p.add_argument("--pictures", type=Path, help="folder for the failure pictures (default: none written)")
    p.add_argument("--categories", nargs="+", help="with --objects: intended objects of these categories only")
    p.add_argument("--sweep", help="NAME=V1,V2,...: run the trials once per value of this grasp-node setting")
    args = p.parse_args(argv)
    sim_args = ["--trials", str(args.trials), "--seed", str(args.seed), "--quiet"]
    if args.objects:
        sim_args += ["--objects", str(args.objects)]
    if args.categories:
        sim_args += ["--categories", *args.categories]
    sim_args += ["--out", str(args.pictures)] if args.pictures else ["--no-pictures", "--out", str(args.out.parent)]
    command = "python benchmarks/bench_sim_grasp.py " + " ".join(sys.argv[1:] if argv is None else argv)
    t0 = time.perf_counter()
    if args.sweep:
        return sweep(args, sim_args, command, t0)
    doc = run(build_parser().parse_args(sim_args))
    doc["command"] = command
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


def sweep(args: argparse.Namespace, sim_args: list[str], command: str, t0: float) -> int:
    """The trials once per value of --sweep's setting; each value's figures (no per-trial details) stored."""
    try:
        name, values = parse_sweep(args.sweep)
    except ValueError as exc:
        print(f"bench_sim_grasp: error: {exc}", file=sys.stderr)
        return 2
    runs = []
    with tempfile.TemporaryDirectory() as tmp:
        for value in values:
            params = swept_params(DEFAULT_PARAMS, name, value, Path(tmp))
            doc = run(build_parser().parse_args([*sim_args, "--params", str(params)]))
            print(f"{name} = {value}:")
            print_summary(doc)
            runs.append({"value": value, "overall": doc["overall"], "per_category": doc["per_category"],
                         "seconds_per_trial": doc["seconds_per_trial"]})
    keep = {k: doc[k] for k in doc if k not in ("overall", "per_category", "per_affordance", "trials_detail",
                                               "seconds_per_trial")}
    out = {**keep, "command": command, "sweep": name, "base_params": str(DEFAULT_PARAMS), "runs": runs,
           "wall_s": round(time.perf_counter() - t0, 1), "load_average_at_end": [round(v, 2) for v in os.getloadavg()]}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(out, indent=1) + "\n")
    best = max(runs, key=lambda r: r["overall"]["compass"]["intent_success"]["k"])
    print(f"most intent successes at {name} = {best['value']}; written {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
