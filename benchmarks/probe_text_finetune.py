"""Whether fine-tuning the sentence encoder on the training intents lifts the text probe's ceiling.

    .venv/bin/python benchmarks/probe_text_finetune.py --data data/small \
        --out benchmarks/results/compassnet/text_ceiling_finetuned.json
    # the larger encoder: --text-path DIR/all-mpnet-base-v2 --out .../text_ceiling_finetuned_mpnet.json

probe_text_ceiling.py measures a frozen encoder. Here every layer of the encoder is trained first
(compass-finetune-text-encoder's fine-tuning, training/finetune_text.py, with the same options), for
`--epochs` passes over the training queries plus their rephrasings with the training-only purposes
(what train.extra_purposes reads), as a classifier over every library category plus "none" (the
abstaining probe's labels) on the L2-normalised sentence embedding, a cosine head with temperature
0.05, AdamW with a one-cycle schedule. Then the abstaining probe of probe_text_ceiling.py runs
unchanged on the fine-tuned embeddings, without and with the rephrasings, so its figures compare cell
for cell with the frozen encoder's. No test query or purpose is seen in fine-tuning; val is used only
for the probe's threshold, as before. MiniLM takes about 20 min on one thread, all-mpnet-base-v2 about
five times that.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import torch
from compass_perception.benchmark.dataset import BenchmarkDir
from compass_perception.training.finetune_text import (
    add_finetune_arguments,
    check_finetune_arguments,
    run_finetune,
    save_encoder,
)
from probe_text_ceiling import abstaining_probe, encode_texts


def main(argv: list[str] | None = None) -> int:
    """Entry point."""
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    add_finetune_arguments(p)
    p.add_argument("--steps", type=int, default=300, help="full-batch Adam steps of the linear probe")
    p.add_argument("--out", help="write the figures as JSON here")
    p.add_argument("--save", help="also save the fine-tuned encoder here (what compass-finetune-text-encoder "
                   "--out writes)")
    args = p.parse_args(argv)
    check_finetune_arguments(p, args)
    enc, record, rephrased = run_finetune(args)
    if args.save:
        save_encoder(enc, args.save, record)
    bench = BenchmarkDir(args.data)
    emb = encode_texts(enc, sorted({q["text"] for q in bench.queries} | {q["text"] for q in rephrased}))
    torch.manual_seed(args.seed)
    result = {"data": str(args.data), "text_encoder": args.text_path or "minilm", "epochs": args.epochs,
              "lr": args.lr, "batch": args.batch, "finetune_queries": record["finetune_queries"],
              "finetune_minutes": record["finetune_minutes"], "final_loss": record["final_loss"]}
    for key, extra in (("abstaining", ()), ("extra_purposes", rephrased)):
        result[key] = ab = abstaining_probe(bench, emb, args.steps, extra=extra)
        best = ab["unseen_best_with_abstention_90"]
        print(f"{key}: val threshold {ab['val_threshold']}: test_unseen target "
              f"{ab['unseen_at_val_threshold']['target_accuracy']:.3f}, abstention "
              f"{ab['unseen_at_val_threshold']['abstention_accuracy']:.3f}; choice {ab['unseen_choice_accuracy']:.3f}; "
              f"best target at abstention >= 0.9 (oracle threshold): {best and round(best['target_accuracy'], 3)}",
              flush=True)
    if args.out:
        Path(args.out).write_text(json.dumps(result, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
