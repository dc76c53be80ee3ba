r"""Accuracy of a checkpoint's intent classifier (head.match_categories) on written intents, by style.

    .venv/bin/python benchmarks/bench_intent_classifier.py \
        --checkpoint src/compass_perception/compass_perception/checkpoints/compassnet \
        --intents src/compass_perception/compass_perception/benchmark/calibration_intents.json

The classifier maps the frozen sentence embedding of an intent to the object category it asks for ("none"
for an intent nothing affords); CompassNet's intent matching scores each instance by it. This prints and
(with --out) writes the fraction of intents whose category it gets right, overall and per style. Use the
calibration intents (validation) to choose recipes; the people's intents are the evaluation set.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections import defaultdict
from pathlib import Path


def main(argv: list[str] | None = None) -> int:
    """Entry point."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0].strip(),
                                 formatter_class=argparse.RawDescriptionHelpFormatter, epilog=__doc__)
    ap.add_argument("--checkpoint", required=True, help="checkpoint directory (config.yaml + model.safetensors)")
    ap.add_argument("--intents", required=True, help="intent file: {'intents': [{text, category, style}]}")
    ap.add_argument("--out", help="write the figures as JSON here")
    args = ap.parse_args(argv)

    import torch
    from compass_perception.benchmark.vocabulary import CATEGORY_INDEX
    from compass_perception.model.modeling_compassnet import CompassNet
    from compass_perception.training.intent_bank import load_intents
    from compass_perception.training.train import resolve_resource

    model = CompassNet.from_pretrained(resolve_resource(args.checkpoint)).eval()
    if model.match is None or not model.cfg.head.match_categories:
        ap.error(f"{args.checkpoint} has no intent classifier (head.match_categories is off)")
    intents = load_intents(args.intents)
    if not intents:
        ap.error(f"{args.intents} holds no intents")
    texts = [e["text"] for e in intents]
    labels = [len(CATEGORY_INDEX) if e["category"] is None else CATEGORY_INDEX[e["category"]] for e in intents]
    with torch.no_grad():
        pred = model.match.text_category(model.intent_embeddings(texts)).argmax(-1).tolist()
    by_style: dict[str, list[bool]] = defaultdict(list)
    for e, p, y in zip(intents, pred, labels, strict=True):
        by_style[e["style"]].append(p == y)
    right = [p == y for p, y in zip(pred, labels, strict=True)]
    res = {
        "checkpoint": args.checkpoint,
        "intents": args.intents,
        "n": len(right),
        "accuracy": sum(right) / len(right),
        "by_style": {s: {"n": len(v), "accuracy": sum(v) / len(v)} for s, v in sorted(by_style.items())},
    }
    print(f"intent classifier, {res['n']} intents: category accuracy {res['accuracy']:.3f}")
    for s, v in res["by_style"].items():
        print(f"  {s:<10} n={v['n']:<4} {v['accuracy']:.3f}")
    if args.out:
        Path(args.out).parent.mkdir(parents=True, exist_ok=True)
        Path(args.out).write_text(json.dumps(res, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
