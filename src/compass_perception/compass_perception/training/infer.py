"""compass-infer: run CompassNet on a saved cloud (npz with `points` (N,3) and optional `instance` (N,))."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np


def build_parser() -> argparse.ArgumentParser:
    """CLI of compass-infer."""
    p = argparse.ArgumentParser(prog="compass-infer", description=__doc__)
    p.add_argument("--cloud", required=True, help="npz with points (N,3) float32 [and instance (N,) int]")
    p.add_argument("--intent", required=True, help='intent text, e.g. "I want to cut paper"')
    p.add_argument("--checkpoint", help="checkpoint dir (default: the shipped checkpoint)")
    p.add_argument("--text-path", help="local text encoder dir of a checkpoint trained with text.kind hf")
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    p.add_argument("--out", help="write an npz with points, instance and per-point affordance")
    p.add_argument("--threads", type=int, default=2, help="torch CPU threads (default 2)")
    return p


def main(argv: list[str] | None = None) -> int:
    """Entry point of compass-infer; exit code 2 with a message on bad input."""
    args = build_parser().parse_args(argv)
    import torch

    from compass_perception.model.predictor import CompassPredictor

    torch.set_num_threads(args.threads)
    try:
        path = Path(args.cloud)
        if not path.is_file():
            raise ValueError(f"cloud file {path} not found")
        try:
            data = np.load(path, allow_pickle=False)
        except (OSError, ValueError) as exc:
            raise ValueError(f"{path} is not a readable npz file: {exc}") from exc
        if "points" not in data:
            raise ValueError(f"{path} has no 'points' array (keys: {sorted(data.keys())})")
        instance = data["instance"] if "instance" in data else None
        predictor = CompassPredictor.from_checkpoint(args.checkpoint, text_path=args.text_path)
        points = data["points"]
        if instance is None:
            from compass_perception.model.predictor import validate_inputs

            points, _ = validate_inputs(points, None, args.intent)
            instance = predictor.instances_from_components(points)
        pred = predictor.predict(points, instance, args.intent)
    except ValueError as exc:
        print(f"compass-infer: {exc}", file=sys.stderr)
        return 2
    result = {
        "target_instance": pred.target_instance,
        "instance_ids": pred.instance_ids.tolist(),
        "instance_scores": [round(float(s), 6) for s in pred.instance_scores],
        "max_affordance": round(pred.max_affordance, 6),
    }
    if args.out:
        np.savez(
            args.out,
            points=np.asarray(points, dtype=np.float32),
            instance=np.asarray(instance, dtype=np.int64),
            affordance=pred.affordance,
        )
        result["out"] = args.out
    if args.json:
        print(json.dumps(result))
    else:
        target = "abstain (no object fits)" if pred.target_instance < 0 else f"instance {pred.target_instance}"
        print(f"target: {target}; max affordance {pred.max_affordance:.3f}")
        for i, s in zip(pred.instance_ids, pred.instance_scores, strict=True):
            print(f"  instance {int(i)}: score {float(s):.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
