r"""`compass-finetune-text-encoder`: fine-tune a sentence encoder on the benchmark's training intents, offline.

Every layer of the encoder (all-MiniLM-L6-v2 by default, or a local transformers sentence model given
with --text-path, e.g. all-mpnet-base-v2 from compass-fetch-text-encoder) is trained to classify each
intent into the library category it asks for, or "none" (CompassNet's intent_category labels), from
its L2-normalised mean-pooled sentence embedding: a cosine head at temperature 0.05, AdamW with a
one-cycle schedule, batches drawn from the training queries plus REPHRASED_VARIANTS rephrasings of each
with the training-only purposes (what train.extra_purposes reads). Val and test queries are never read.

It writes a local model directory (save_pretrained) that CompassNet trains and loads with
`model.text.kind: hf`, `model.text.path: DIR`, and `finetune.json` beside the weights: the recipe, the
loss, and the SHA-256 of the base and the fine-tuned weights.

    compass-finetune-text-encoder --data data/small --text-path DIR/all-mpnet-base-v2 \
        --epochs 0.5 --threads 2 --out DIR/mpnet-intents     # about 30 min on 2 cores

With --calibration-holdout it also leaves out the purposes of benchmark.dataset.calibration_purposes(seed),
as compass-train does with train.calibration_holdout, so that val's queries with those purposes stay
phrasings neither the encoder nor CompassNet has read, for calibrating the abstention threshold.
With --extra-templates the rephrasings are also re-rendered with queries.TRAINING_TEMPLATES, for a
CompassNet trained with train.extra_templates; with --more-purposes they also draw the second round of
training-only purposes, for one trained with train.more_purposes.

The run is seeded: the same command with the same --threads repeats its losses step for step.
"""

from __future__ import annotations

import argparse
import json
import random
import sys
import time
from pathlib import Path

import torch
import torch.nn.functional as F
from tqdm import tqdm

from ..benchmark.dataset import (
    REPHRASED_VARIANTS,
    BenchmarkDir,
    Rephraser,
    calibration_purposes,
    intent_category,
    select_queries,
)
from ..benchmark.vocabulary import CATEGORY_INDEX
from ..model.configuration_compassnet import TextEncoderConfig
from ..model.fetch_text_encoder import sha256
from ..model.text_encoder import TextEncoder, resolve_text_path, sentence_embedding

#: Temperature of the cosine classifier the encoder is fine-tuned under.
TEMPERATURE = 0.05
#: Written beside the fine-tuned weights.
RECORD_FILE = "finetune.json"


def training_rows(bench: BenchmarkDir, held: frozenset[str] = frozenset(), templates: bool = False,
                  more: bool = False) -> tuple[list[dict], list[dict]]:
    """The training queries and their REPHRASED_VARIANTS rephrasings with the training-only purposes (seed 0).

    Queries with a purpose in `held` are left out, and no rephrasing draws one (calibration hold-out).
    With `templates` the rephrasings also take the training-only templates (as train.extra_templates),
    with `more` the second round of training-only purposes (as train.more_purposes).
    """
    train = select_queries([q for q in bench.queries if q["split"] == "train"], exclude_purposes=held)
    return train, Rephraser(exclude=held, templates=templates, more=more).variants(train, REPHRASED_VARIANTS, seed=0)


def finetune(enc: TextEncoder, rows: list[dict], epochs: float, lr: float, batch: int, seed: int,
             progress: bool = True) -> list[float]:
    """Train every layer of `enc`'s backbone to classify each query's intent category (or none). Returns losses."""
    if not rows:
        raise ValueError("no training queries to fine-tune on")
    rng = random.Random(seed)
    torch.manual_seed(seed)
    head = torch.nn.Linear(enc.hidden, len(CATEGORY_INDEX) + 1, bias=False)
    opt = torch.optim.AdamW([{"params": enc.backbone.parameters(), "lr": lr},
                             {"params": head.parameters(), "lr": 1e-3}], weight_decay=0.01)
    steps = max(1, int(len(rows) * epochs / batch))
    sched = torch.optim.lr_scheduler.OneCycleLR(opt, max_lr=[lr, 1e-3], total_steps=steps, pct_start=0.1)
    enc.backbone.train()
    losses = []
    for _ in tqdm(range(steps), desc="fine-tune", disable=not progress, dynamic_ncols=True):
        chunk = rng.sample(rows, min(batch, len(rows)))
        emb = sentence_embedding(*enc.raw_features([q["text"] for q in chunk]))
        logits = emb @ F.normalize(head.weight, dim=-1).T / TEMPERATURE
        loss = F.cross_entropy(logits, torch.tensor([intent_category(q) for q in chunk]))
        opt.zero_grad()
        loss.backward()
        opt.step()
        sched.step()
        losses.append(float(loss.detach()))
    enc.backbone.eval()
    return losses


def save_encoder(enc: TextEncoder, out: str | Path, record: dict | None = None) -> Path:
    """The fine-tuned backbone and its tokenizer as a local transformers dir (text.kind hf, text.path).

    With `record`, also RECORD_FILE: the record plus the SHA-256 of the saved weights.
    """
    out = Path(out)
    enc.backbone.save_pretrained(out)
    enc.tokenizer.save_pretrained(out)
    if record is not None:
        record = {**record, "weights_sha256": sha256(out / "model.safetensors")}
        (out / RECORD_FILE).write_text(json.dumps(record, indent=1) + "\n")
    return out


def build_parser() -> argparse.ArgumentParser:
    """CLI of compass-finetune-text-encoder."""
    p = argparse.ArgumentParser(prog="compass-finetune-text-encoder", description=__doc__.split("\n")[0])
    add_finetune_arguments(p)
    p.add_argument("--out", required=True, help="directory to write the fine-tuned encoder to (must not exist)")
    return p


def add_finetune_arguments(p: argparse.ArgumentParser) -> None:
    """The fine-tuning options (shared with benchmarks/probe_text_finetune.py)."""
    p.add_argument("--data", required=True, help="benchmark root (compass-dataset generate --out DIR)")
    p.add_argument("--text-path", help="a local transformers sentence model dir to start from instead of the "
                   "packaged all-MiniLM-L6-v2 (e.g. DIR/all-mpnet-base-v2)")
    p.add_argument("--epochs", type=float, default=1.0, help="passes over the training queries + rephrasings")
    p.add_argument("--lr", type=float, default=3e-5, help="peak learning rate of the encoder's layers")
    p.add_argument("--batch", type=int, default=64, help="queries per step")
    p.add_argument("--threads", type=int, default=1, help="torch CPU threads")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--calibration-holdout", action="store_true",
                   help="leave out the purposes compass-train's train.calibration_holdout holds out (by --seed)")
    p.add_argument("--extra-templates", action="store_true",
                   help="rephrase with the training-only templates too (as train.extra_templates)")
    p.add_argument("--more-purposes", action="store_true",
                   help="rephrase with the second round of training-only purposes too (as train.more_purposes)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


def check_finetune_arguments(p: argparse.ArgumentParser, args: argparse.Namespace) -> None:
    """Exit with a usage error on values fine-tuning cannot run with."""
    if args.epochs <= 0 or args.lr <= 0 or args.batch < 2 or args.threads < 1:
        p.error("--epochs and --lr must be > 0, --batch >= 2 and --threads >= 1")


def run_finetune(args: argparse.Namespace) -> tuple[TextEncoder, dict, list[dict]]:
    """Load the base encoder, fine-tune it as `args` say. Returns it, its record and the rephrasings."""
    torch.set_num_threads(args.threads)
    bench = BenchmarkDir(args.data)
    cfg = TextEncoderConfig(kind="hf", path=args.text_path, freeze=False) if args.text_path else \
        TextEncoderConfig(freeze=False)
    base = resolve_text_path(cfg)
    enc = TextEncoder(cfg, out_dim=8)
    held = calibration_purposes(args.seed) if args.calibration_holdout else frozenset()
    train, rephrased = training_rows(bench, held, args.extra_templates, args.more_purposes)
    rows = train + rephrased
    start = time.perf_counter()
    losses = finetune(enc, rows, args.epochs, args.lr, args.batch, args.seed, not args.no_progress)
    minutes = (time.perf_counter() - start) / 60
    tail = losses[-50:]
    name = base.name if args.text_path else "all-MiniLM-L6-v2"
    record = {"data": str(args.data), "base": name, "base_sha256": sha256(base / "model.safetensors")
              if (base / "model.safetensors").is_file() else None,
              "epochs": args.epochs, "lr": args.lr, "batch": args.batch, "seed": args.seed,
              "threads": args.threads, "calibration_holdout": bool(held),
              "extra_templates": args.extra_templates, "more_purposes": args.more_purposes, "steps": len(losses),
              "finetune_queries": len(rows),
              "finetune_minutes": round(minutes, 1), "final_loss": sum(tail) / len(tail)}
    print(f"fine-tuned {name} on {len(rows)} queries, {len(losses)} steps in {minutes:.1f} min; "
          f"final loss {record['final_loss']:.3f}", flush=True)
    return enc, record, rephrased


def main(argv: list[str] | None = None) -> int:
    """Entry point."""
    p = build_parser()
    args = p.parse_args(argv)
    check_finetune_arguments(p, args)
    if Path(args.out).exists():
        p.error(f"--out {args.out} exists: give a new directory")
    try:
        enc, record, _ = run_finetune(args)
    except ValueError as exc:
        print(f"compass-finetune-text-encoder: {exc}", file=sys.stderr)
        return 2
    out = save_encoder(enc, args.out, record)
    saved = json.loads((out / RECORD_FILE).read_text())
    print(json.dumps({"out": str(out), "weights_sha256": saved["weights_sha256"]}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
