"""Does an object-category opinion learned on procedural shapes carry over to real ones? Printed as JSON.

    .venv/bin/python benchmarks/record.py --out benchmarks/results/grounding/shape_prior_transfer.json -- \
        .venv/bin/python benchmarks/bench_shape_prior.py --data data/mixed_jit \
        --checkpoint src/compass_perception/compass_perception/checkpoints/compassnet_small_partial

Reads the training split of a mixed benchmark (procedural instances beside real-mesh ones) in the
perceived view. Fits the shape-profile prior (model/shape_prior.py) on the procedural instances alone, for
each number of steps and seed, and reports how often it names the category of the real instances, which
it never saw. For comparison: the category head of `--checkpoint`, a network trained on procedural
shapes only (the default's procedural stage), on the same real instances. Only training-split objects
are read: this is how the prior's recipe (its number of steps) was chosen without a held-out object.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
import torch
from compass_perception.benchmark.dataset import CompassDataset, collate, instance_categories, is_real_mesh
from compass_perception.benchmark.vocabulary import CATEGORIES
from compass_perception.model.modeling_compassnet import CompassNet
from compass_perception.model.shape_prior import ShapePrior
from compass_perception.training.fit_shape_prior import profile_dataset


def head_accuracy(checkpoint: Path, data: Path, split: str, view: str) -> tuple[float, int]:
    """Top-1 category accuracy of a checkpoint's category head on the real-mesh instances of `split`."""
    model = CompassNet.from_pretrained(checkpoint).eval()
    ds = CompassDataset(data, split, points_per_object=2048, view=view, seed=0)
    first: dict[str, int] = {}
    for i, q in enumerate(ds.queries):
        first.setdefault(q["composition"], i)
    right = total = 0
    with torch.no_grad():
        for cid, i in first.items():
            comp = ds.bench.compositions[cid]
            real = {int(s["slot"]) for s in comp["instances"] if is_real_mesh(s)}
            if not real:
                continue
            out = model._run(collate([ds[i]]))
            pred = model.match.category_head(out["match_emb"]).argmax(-1)
            cats = instance_categories(comp)
            for g, slot in enumerate(out["ib"].instance_id.tolist()):
                if slot in real:
                    right += int(pred[g]) == int(cats[slot])
                    total += 1
    return right / max(total, 1), total


def main(argv: list[str] | None = None) -> int:
    """Entry point."""
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--data", type=Path, required=True, help="mixed benchmark (compass-dataset --real-meshes)")
    p.add_argument("--checkpoint", type=Path, help="a procedural-only checkpoint to compare its category head")
    p.add_argument("--steps", type=int, nargs="+", default=[150, 300, 600])
    p.add_argument("--seeds", type=int, default=5)
    p.add_argument("--view", default="perceived")
    p.add_argument("--threads", type=int, default=1)
    args = p.parse_args(argv)
    torch.set_num_threads(args.threads)
    feats, labels, real, info = profile_dataset(args.data, "train", args.view, progress=False)
    if not real.any() or real.all():
        print("bench_shape_prior: the split needs both procedural and real-mesh instances", file=sys.stderr)
        return 2
    x, y = torch.from_numpy(feats), torch.from_numpy(labels)
    fit_x, fit_y, test_x, test_y = x[~real], y[~real], x[real], y[real]
    res = {"data": info, "fitted_on": int((~real).sum()), "tested_on_real": int(real.sum()), "prior": {}}
    for steps in args.steps:
        acc = []
        for seed in range(args.seeds):
            prior = ShapePrior(len(CATEGORIES))
            prior.fit(fit_x, fit_y, steps=steps, seed=seed)
            with torch.no_grad():
                acc.append(float((prior.log_probs_of(test_x).argmax(-1) == test_y).float().mean()))
        res["prior"][str(steps)] = {"per_seed": [round(a, 4) for a in acc], "mean": round(float(np.mean(acc)), 4)}
    if args.checkpoint:
        a, n = head_accuracy(args.checkpoint, args.data, "train", args.view)
        res["category_head"] = {"checkpoint": str(args.checkpoint), "accuracy": round(a, 4), "instances": n}
    print(json.dumps(res))
    return 0


if __name__ == "__main__":
    sys.exit(main())
