"""Whether fine-tuning the sentence encoder on the training intents lifts the text probe's ceiling.

    .venv/bin/python benchmarks/probe_text_finetune.py --data data/small \
        --out benchmarks/results/compassnet/text_ceiling_finetuned.json
    # the larger encoder: --text-path DIR/all-mpnet-base-v2 --out .../text_ceiling_finetuned_mpnet.json

probe_text_ceiling.py measures a frozen encoder. Here every layer of the encoder is trained first, for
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
import random
import sys
import time
from pathlib import Path

import torch
import torch.nn.functional as F
from compass_perception.benchmark.dataset import BenchmarkDir, intent_category
from compass_perception.benchmark.vocabulary import CATEGORY_INDEX
from compass_perception.model.configuration_compassnet import TextEncoderConfig
from compass_perception.model.text_encoder import TextEncoder, sentence_embedding
from probe_text_ceiling import abstaining_probe, encode_texts, rephrased_training_queries
from tqdm import tqdm

#: Temperature of the cosine classifier the encoder is fine-tuned under.
TEMPERATURE = 0.05


def finetune(enc: TextEncoder, rows: list[dict], epochs: float, lr: float, batch: int, seed: int,
             progress: bool = True) -> list[float]:
    """Train every layer of `enc`'s backbone to classify each query's intent category (or none). Returns losses."""
    rng = random.Random(seed)
    torch.manual_seed(seed)
    head = torch.nn.Linear(enc.hidden, len(CATEGORY_INDEX) + 1, bias=False)
    opt = torch.optim.AdamW([{"params": enc.backbone.parameters(), "lr": lr},
                             {"params": head.parameters(), "lr": 1e-3}], weight_decay=0.01)
    steps = max(1, int(len(rows) * epochs / batch))
    sched = torch.optim.lr_scheduler.OneCycleLR(opt, max_lr=[lr, 1e-3], total_steps=steps, pct_start=0.1)
    enc.backbone.train()
    losses = []
    for _ in tqdm(range(steps), desc="fine-tune", disable=not progress):
        chunk = rng.sample(rows, batch)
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


def save_encoder(enc: TextEncoder, out: str | Path) -> Path:
    """The fine-tuned backbone and its tokenizer as a local transformers dir (text.kind hf, text.path)."""
    out = Path(out)
    enc.backbone.save_pretrained(out)
    enc.tokenizer.save_pretrained(out)
    return out


def main(argv: list[str] | None = None) -> int:
    """Entry point."""
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--data", required=True, help="benchmark root (compass-dataset generate --out DIR)")
    p.add_argument("--text-path", help="a local transformers sentence model dir instead of MiniLM (text.kind: hf)")
    p.add_argument("--epochs", type=float, default=1.0, help="passes over the training queries + rephrasings")
    p.add_argument("--lr", type=float, default=3e-5, help="peak learning rate of the encoder's layers")
    p.add_argument("--batch", type=int, default=64)
    p.add_argument("--steps", type=int, default=300, help="full-batch Adam steps of the linear probe")
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--no-progress", action="store_true")
    p.add_argument("--out", help="write the figures as JSON here")
    p.add_argument("--save", help="also save the fine-tuned encoder here (save_pretrained: a local model dir that "
                   "text.kind hf / text.path can load)")
    args = p.parse_args(argv)
    if args.epochs <= 0 or args.lr <= 0 or args.batch < 2:
        p.error("--epochs and --lr must be > 0 and --batch >= 2")
    torch.set_num_threads(args.threads)
    bench = BenchmarkDir(args.data)
    cfg = TextEncoderConfig(kind="hf", path=args.text_path, freeze=False) if args.text_path else \
        TextEncoderConfig(freeze=False)
    enc = TextEncoder(cfg, out_dim=8)
    train = [q for q in bench.queries if q["split"] == "train"]
    rephrased = rephrased_training_queries(train)
    rows = train + rephrased
    start = time.perf_counter()
    losses = finetune(enc, rows, args.epochs, args.lr, args.batch, args.seed, not args.no_progress)
    minutes = (time.perf_counter() - start) / 60
    final_loss = sum(losses[-50:]) / len(losses[-50:])
    print(f"fine-tuned on {len(rows)} queries in {minutes:.1f} min; final loss {final_loss:.3f}", flush=True)
    if args.save:
        save_encoder(enc, args.save)
    emb = encode_texts(enc, sorted({q["text"] for q in bench.queries} | {q["text"] for q in rephrased}))
    torch.manual_seed(args.seed)
    result = {"data": str(args.data), "text_encoder": args.text_path or "minilm", "epochs": args.epochs,
              "lr": args.lr, "batch": args.batch, "finetune_queries": len(rows),
              "finetune_minutes": round(minutes, 1), "final_loss": final_loss}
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
