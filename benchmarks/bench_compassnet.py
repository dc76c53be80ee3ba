"""CompassNet inference latency (p50/p95) and parameter counts at inference, with and without BCR.

    OMP_NUM_THREADS=2 .venv/bin/python benchmarks/bench_compassnet.py --threads 2 \
        [--checkpoint DIR] [--data data/small] --json --out benchmarks/results/compassnet/latency.json

Scenes: 2, 3 and 4 objects x 2048 points (real benchmark compositions when --data is given, else
separated random blobs), one intent per call through CompassPredictor.predict (the node's code path).
"cached intent" repeats one intent (the frozen text encoder's cache hits); "new intent" clears the
cache before every call, so MiniLM runs each time. The model without BCR is built from the same
config with bcr.enabled=false and the same weights: BCR is training-only, so both must match.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import platform
import time
from pathlib import Path

import numpy as np
import torch
from compass_perception.model.modeling_compassnet import CompassNet
from compass_perception.model.predictor import CompassPredictor, default_checkpoint


def count_parameters(model: CompassNet) -> dict[str, int]:
    """Parameters by part; 'inference' excludes BCR heads (never run by predict)."""
    parts = {"point_encoder": 0, "text_backbone": 0, "fusion_and_heads": 0, "training_only_heads": 0}
    for name, p in model.named_parameters():
        if name.startswith("text_encoder.backbone."):
            parts["text_backbone"] += p.numel()
        elif name.startswith("point_encoder."):
            parts["point_encoder"] += p.numel()
        elif name.startswith(("bcr.", "bcr_grouping.", *model._unsaved_prefixes())):  # training-only heads
            parts["training_only_heads"] += p.numel()
        else:
            parts["fusion_and_heads"] += p.numel()
    parts["inference_without_text_backbone"] = parts["point_encoder"] + parts["fusion_and_heads"]
    parts["inference_total"] = parts["inference_without_text_backbone"] + parts["text_backbone"]
    return parts


def scenes(n_obj: int, points: int, data: str | None, count: int) -> list[tuple[np.ndarray, np.ndarray]]:
    """`count` scenes of `n_obj` objects x `points` points."""
    out = []
    if data:
        from compass_perception.benchmark.dataset import CompassDataset

        ds = CompassDataset(data, "test_seen", points_per_object=points)
        for i in range(len(ds)):
            s = ds[i]
            ids = np.unique(s["instance"])
            if len(ids) >= n_obj:
                keep = np.isin(s["instance"], ids[:n_obj])
                out.append((s["points"][keep], s["instance"][keep]))
            if len(out) == count:
                return out
    rng = np.random.default_rng(0)
    while len(out) < count:
        pts = np.concatenate([rng.normal(size=(points, 3)) * 0.03 + [0.15 * k, 0, 0] for k in range(n_obj)])
        out.append((pts.astype(np.float32), np.repeat(np.arange(n_obj), points)))
    return out


def time_predictor(pred: CompassPredictor, cloud: list, intents: list[str], new_intent: bool, reps: int) -> list[float]:
    """Wall-clock ms per predict call."""
    times = []
    for r in range(reps):
        pts, inst = cloud[r % len(cloud)]
        intent = intents[r % len(intents)]
        if new_intent:
            pred.model.text_encoder._cache.clear()
        t0 = time.perf_counter()
        pred.predict(pts, inst, intent)
        times.append((time.perf_counter() - t0) * 1000)
    return times


def main() -> None:
    """Print (and optionally write) the figures."""
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--checkpoint", default=None, help="default: the shipped checkpoint")
    p.add_argument("--text-path", default=None, help="text encoder dir of a text.kind=hf checkpoint")
    p.add_argument("--data", default=None, help="benchmark root for real scenes (optional)")
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--points", type=int, default=2048)
    p.add_argument("--reps", type=int, default=30)
    p.add_argument("--json", action="store_true")
    p.add_argument("--out", default=None)
    args = p.parse_args()
    torch.set_num_threads(args.threads)
    ck = Path(args.checkpoint) if args.checkpoint else default_checkpoint()
    with_bcr = CompassPredictor.from_checkpoint(ck, text_path=args.text_path)
    exp = with_bcr.model.experiment
    cfg_no_bcr = dataclasses.replace(exp.model, bcr=dataclasses.replace(exp.model.bcr, enabled=False))
    model_no_bcr = CompassNet(cfg_no_bcr)
    model_no_bcr.load_state_dict(with_bcr.model.state_dict(), strict=False)
    without_bcr = CompassPredictor(model_no_bcr.eval())
    intents = ["I want to cut paper", "something to pour water with", "I need to tighten a screw",
               "I want to play music", "help me open the bottle", "I want to sit down"]
    res: dict = {
        "checkpoint": str(ck), "text_encoder": Path(exp.model.text.path or "all-MiniLM-L6-v2").name,
        "threads": args.threads, "points_per_object": args.points, "reps": args.reps,
        "cpu": platform.processor() or platform.machine(), "cpus_visible": os.cpu_count(),
        "load_average_1min": os.getloadavg()[0],
        "parameters_with_bcr": count_parameters(with_bcr.model),
        "parameters_without_bcr": count_parameters(model_no_bcr),
        "latency_ms": {},
    }
    for n_obj in (2, 3, 4):
        cloud = scenes(n_obj, args.points, args.data, 8)
        row = {}
        for label, pred in (("with_bcr", with_bcr), ("without_bcr", without_bcr)):
            for mode, new in (("cached_intent", False), ("new_intent", True)):
                time_predictor(pred, cloud, intents, new, 10)  # warm-up (allocator, caches)
                ts = time_predictor(pred, cloud, intents, new, args.reps)
                row[f"{label}/{mode}"] = {"p50": float(np.percentile(ts, 50)), "p95": float(np.percentile(ts, 95))}
        res["latency_ms"][f"{n_obj}x{args.points}"] = row
    res["load_average_1min_after"] = os.getloadavg()[0]
    if args.out:
        Path(args.out).parent.mkdir(parents=True, exist_ok=True)
        Path(args.out).write_text(json.dumps(res, indent=1))
    if args.json:
        print(json.dumps(res))
    else:
        print(f"checkpoint {ck}, {args.threads} threads, load average {res['load_average_1min']:.1f}")
        for key, val in res["parameters_with_bcr"].items():
            print(f"  params {key:<34} {val:>10,d}   without BCR: {res['parameters_without_bcr'][key]:>10,d}")
        for scene, row in res["latency_ms"].items():
            for k, v in row.items():
                print(f"  {scene:<8} {k:<26} p50 {v['p50']:7.1f} ms  p95 {v['p95']:7.1f} ms")


if __name__ == "__main__":
    main()
