"""compass-fit-shape-prior: fit CompassNet's shape-profile prior (model/shape_prior.py) into a checkpoint.

    compass-fit-shape-prior --checkpoint runs/default3/final --data data/mixed_jit data/mixed_jit13 \
        --weight 1.0 --out runs/default3_prior

Reads every instance of the training split of each benchmark folder, in the view the checkpoint was
trained on (its train.view: for the default, as the stack's perception stage hands objects over),
computes its outline profile and fits the prior's MLP to the instances' categories. Writes a copy of the
checkpoint with the prior in its weights and head.shape_prior = --weight in its config, and
`shape_prior_fit.json` (data, instances, accuracy, commit, command). Only training splits are read: the
weight and the abstention threshold are then chosen on val (`compass-eval --calibrate`).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

from compass_perception.benchmark.dataset import CompassDataset, instance_categories, is_real_mesh
from compass_perception.model.modeling_compassnet import CONFIG_FILE, WEIGHTS_FILE, CompassNet
from compass_perception.model.shape_prior import N_FEATURES, ShapePrior, profile_descriptor

#: instances with fewer points than this in the view are left out of the fit (and counted)
MIN_POINTS = 5


def profile_dataset(data: Path, split: str, view: str,
                    progress: bool = True) -> tuple[np.ndarray, np.ndarray, np.ndarray, dict]:
    """Outline features (N, F), category labels (N,) and real-mesh flags (N,) of every instance of `split`.

    One view per scene (the instances of a scene are seen together).
    """
    ds = CompassDataset(data, split, points_per_object=2048, view=view, seed=0)
    ids = sorted({q["composition"] for q in ds.queries})
    feats, labels, real, few = [], [], [], 0
    for cid in tqdm(ids, desc=f"profiles {data.name}/{split}", disable=not progress, unit="scene"):
        pts, inst, _ = ds.bench.view(cid, view)
        comp = ds.bench.compositions[cid]
        cats = instance_categories(comp)
        for s in comp["instances"]:
            m = inst == int(s["slot"])
            if int(m.sum()) < MIN_POINTS or cats[int(s["slot"])] < 0:
                few += 1
                continue
            feats.append(profile_descriptor(torch.from_numpy(pts[m].astype(np.float32))).numpy())
            labels.append(int(cats[int(s["slot"])]))
            real.append(is_real_mesh(s))
    info = {"data": str(data), "split": split, "view": view, "scenes": len(ids), "instances": len(labels),
            "real_instances": int(sum(real)), "left_out_few_points": few}
    return (np.asarray(feats, np.float32).reshape(-1, N_FEATURES), np.asarray(labels, np.int64),
            np.asarray(real, bool), info)


def build_parser() -> argparse.ArgumentParser:
    """Arguments of compass-fit-shape-prior."""
    p = argparse.ArgumentParser(prog="compass-fit-shape-prior", description=__doc__.split("\n")[0])
    p.add_argument("--checkpoint", type=Path, required=True, help="CompassNet checkpoint with category matching")
    p.add_argument("--data", type=Path, nargs="+", required=True, help="benchmark folders (compass-dataset)")
    p.add_argument("--split", default="train", help="split to fit on (default train; never a test split)")
    p.add_argument("--weight", type=float, default=1.0, help="head.shape_prior of the written checkpoint (default 1)")
    p.add_argument("--steps", type=int, default=150,
                   help="full-batch optimiser steps (default 150, chosen by benchmarks/bench_shape_prior.py: fitted on "
                   "procedural objects alone, longer fits named fewer real ones right)")
    p.add_argument("--seed", type=int, default=0, help="initialisation seed (default 0)")
    p.add_argument("--out", type=Path, required=True, help="checkpoint folder to write")
    p.add_argument("--threads", type=int, default=0, help="torch threads (default: torch's)")
    p.add_argument("--no-progress", action="store_true", help="no progress bars")
    return p


def main(argv: list[str] | None = None) -> int:
    """Entry point of compass-fit-shape-prior."""
    args = build_parser().parse_args(argv)
    if args.split.startswith("test"):
        print("compass-fit-shape-prior: fit on train (or val), never on a test split", file=sys.stderr)
        return 2
    if not args.weight > 0 or args.steps < 1:
        print("compass-fit-shape-prior: --weight must be > 0 and --steps >= 1", file=sys.stderr)
        return 2
    if args.threads:
        torch.set_num_threads(args.threads)
    commit = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True,
                            cwd=Path(__file__).parent).stdout.strip() or "unknown"
    t0 = time.perf_counter()
    try:
        model = CompassNet.from_pretrained(args.checkpoint)
        exp = model.experiment
        if not (exp.model.head.intent_match and exp.model.head.match_categories):
            raise ValueError(f"checkpoint {args.checkpoint} has no category-factorised matching "
                             "(head.intent_match and head.match_categories): the prior has nothing to join")
        view = exp.train.view
        parts = [profile_dataset(d, args.split, view, not args.no_progress) for d in args.data]
    except (ValueError, FileNotFoundError) as exc:
        print(f"compass-fit-shape-prior: {exc}", file=sys.stderr)
        return 2
    feats = torch.from_numpy(np.concatenate([part[0] for part in parts]))
    labels = torch.from_numpy(np.concatenate([part[1] for part in parts]))
    if len(labels) == 0:
        print("compass-fit-shape-prior: no instance with enough points in the data", file=sys.stderr)
        return 2
    prior = ShapePrior(model.match.category_head.out_features)
    accuracy = prior.fit(feats, labels, steps=args.steps, seed=args.seed)

    exp = dataclasses.replace(exp, model=dataclasses.replace(
        exp.model, head=dataclasses.replace(exp.model.head, shape_prior=args.weight)))
    out_model = CompassNet(exp.model)
    state = dict(model.state_dict())
    state.update({f"match.shape_prior.{k}": v for k, v in prior.state_dict().items()})
    out_model.load_state_dict(state, strict=False)
    if args.out.resolve() != args.checkpoint.resolve():
        args.out.mkdir(parents=True, exist_ok=True)
        for f in args.checkpoint.iterdir():  # model card, metrics and calibration travel with the weights
            if f.is_file() and f.name not in (WEIGHTS_FILE, CONFIG_FILE):
                shutil.copy2(f, args.out / f.name)
    out_model.save_pretrained(args.out, exp)
    report = {
        "command": "compass-fit-shape-prior " + " ".join(argv if argv is not None else sys.argv[1:]),
        "commit": commit, "checkpoint": str(args.checkpoint), "weight": args.weight, "steps": args.steps,
        "seed": args.seed, "data": [part[3] for part in parts], "instances": int(len(labels)),
        "training_accuracy": round(accuracy, 4), "seconds": round(time.perf_counter() - t0, 1),
    }
    (args.out / "shape_prior_fit.json").write_text(json.dumps(report, indent=1))
    print(f"shape prior: {len(labels)} instances, training accuracy {accuracy:.3f}; wrote {args.out} "
          f"(head.shape_prior {args.weight}); choose the abstention threshold on val: compass-eval --calibrate")
    return 0


if __name__ == "__main__":
    sys.exit(main())
