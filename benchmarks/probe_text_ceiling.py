"""How far the frozen text encoder's sentence embedding alone carries the object choice to new phrasings.

    .venv/bin/python benchmarks/probe_text_ceiling.py --data data/small \
        --out benchmarks/results/compassnet/text_ceiling.json

A probe with an oracle for geometry: each positive query's scene is given as its list of object
categories, and the probe picks one from the query's all-MiniLM-L6-v2 sentence embedding (mean-pooled,
L2-normalised) alone, either by nearest training query (kNN, max cosine over the training queries that
target each category) or by a linear softmax classifier trained on the training queries. Accuracy on
test_unseen bounds what any model that reads the intent through this embedding and recognises the
objects perfectly can reach on held-out phrasings and verbs; val/test_seen share the training phrasings.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F
from compass_perception.benchmark.dataset import BenchmarkDir
from compass_perception.model.configuration_compassnet import TextEncoderConfig
from compass_perception.model.text_encoder import TextEncoder, masked_mean


def sentence_embeddings(texts: list[str], batch: int = 256) -> dict[str, torch.Tensor]:
    """Text -> L2-normalised mean of the frozen MiniLM token features (CompassNet's intent-match input)."""
    enc = TextEncoder(TextEncoderConfig(), out_dim=8)
    out = {}
    for i in range(0, len(texts), batch):
        chunk = texts[i : i + batch]
        emb = F.normalize(masked_mean(*enc.raw_features(chunk)), dim=-1)
        out.update(zip(chunk, emb, strict=True))
        enc._cache.clear()
    return out


def main(argv: list[str] | None = None) -> int:
    """Entry point."""
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--data", required=True, help="benchmark root (compass-dataset generate --out DIR)")
    p.add_argument("--steps", type=int, default=300, help="full-batch Adam steps of the linear probe")
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--out", help="write the figures as JSON here")
    args = p.parse_args(argv)
    torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    bench = BenchmarkDir(args.data)
    queries = [q for q in bench.queries if q["kind"] == "positive"]
    emb = sentence_embeddings(sorted({q["text"] for q in queries}))
    cats = sorted({i["category"] for c in bench.compositions.values() for i in c["instances"]})
    index = {c: i for i, c in enumerate(cats)}
    train = [q for q in queries if q["split"] == "train"]
    x = torch.stack([emb[q["text"]] for q in train])
    y = torch.tensor([index[q["target_category"]] for q in train])
    probe = torch.nn.Linear(x.shape[1], len(cats))
    opt = torch.optim.Adam(probe.parameters(), 1e-2, weight_decay=1e-4)
    for _ in range(args.steps):
        opt.zero_grad()
        F.cross_entropy(probe(x), y).backward()
        opt.step()
    result = {"data": str(args.data), "n_train_queries": len(train), "splits": {}}
    with torch.no_grad():
        for split in ("val", "test_seen", "test_unseen"):
            rows = [q for q in queries if q["split"] == split]
            knn_ok = lin_ok = 0
            for q in rows:
                slots = sorted(bench.compositions[q["composition"]]["instances"], key=lambda i: i["slot"])
                present = [i["category"] for i in slots]
                e = emb[q["text"]]
                knn = [float((x[y == index[c]] @ e).max()) if bool((y == index[c]).any()) else -1.0 for c in present]
                lin = probe(e)[[index[c] for c in present]]
                target = present[q["target_instance"]]
                knn_ok += present[int(np.argmax(knn))] == target
                lin_ok += present[int(lin.argmax())] == target
            chance = float(np.mean([1 / len(bench.compositions[q["composition"]]["instances"]) for q in rows]))
            result["splits"][split] = {"n_positive": len(rows), "knn_accuracy": knn_ok / len(rows),
                                       "linear_accuracy": lin_ok / len(rows), "chance": chance}
            print(f"{split}: {len(rows)} positives, kNN {knn_ok / len(rows):.3f}, linear {lin_ok / len(rows):.3f}, "
                  f"chance {chance:.3f}", flush=True)
    if args.out:
        Path(args.out).write_text(json.dumps(result, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
