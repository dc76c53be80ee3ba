"""How far the frozen text encoder's sentence embedding alone carries the object choice to new phrasings.

    .venv/bin/python benchmarks/probe_text_ceiling.py --data data/small \
        --out benchmarks/results/compassnet/text_ceiling.json

A probe with an oracle for geometry: each positive query's scene is given as its list of object
categories, and the probe picks one from the query's all-MiniLM-L6-v2 sentence embedding (mean-pooled,
L2-normalised) alone, either by nearest training query (kNN, max cosine over the training queries that
target each category) or by a linear softmax classifier trained on the training queries. Accuracy on
test_unseen bounds what any model that reads the intent through this embedding and recognises the
objects perfectly can reach on held-out phrasings and verbs; val/test_seen share the training phrasings.

A second probe adds abstention: a linear softmax over every library category plus "none", trained on
all training queries (positives: the target's category; negatives: the absent category whose purpose
they name, else "none"; what head.match_categories learns). The score of a scene is its best present
category's probability; it abstains below a threshold. Reported at the threshold compass-eval's rule
picks on val, and as the trade-off on test_unseen itself (the best target accuracy at any threshold
keeping abstention >= 90%: an oracle threshold, so a ceiling, never a result). It runs twice: trained
on all of train and calibrated on all of val, and as train.calibration_holdout does it (trained without
the calibration purposes, calibrated on val's queries with them: phrasings the probe has not seen).

A third measurement asks whether more varied training phrasings would close the gap: the abstaining
probe is trained on the queries of only the first 1, 2, 3 or all 4 seen purposes of every (category,
affordance) (lists of 3 keep at most 3; the same share of the seen negative purposes), and its
test_unseen figures are printed per purpose count, with a least-squares line in log(purposes) and the
count where that line, extended beyond the data, would reach 90% (an extrapolation, labelled as one).

A fourth measures it instead of extrapolating: the abstaining probe trained on the training queries plus
2 rephrasings of each with the training-only purposes (vocabulary.EXTRA_PURPOSES, about 20 phrasings per
list in all; what train.extra_purposes feeds CompassNet's intent classifier), on the same test_unseen.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F
from compass_perception.benchmark.dataset import (
    BenchmarkDir,
    calibration_purposes,
    intent_category,
    select_queries,
)
from compass_perception.benchmark.vocabulary import CATEGORIES, CATEGORY_INDEX, EXTRA_PURPOSES, NEGATIVE_PURPOSES
from compass_perception.model.configuration_compassnet import TextEncoderConfig
from compass_perception.model.text_encoder import TextEncoder, sentence_embedding
from compass_perception.training.evaluate import choose_threshold
from compass_perception.training.finetune_text import training_rows

#: The longest seen-purpose list of any (category, affordance) (4; a few have 3).
SEEN_PURPOSES_PER_LIST = max(len(p.seen) for cat in CATEGORIES.values() for p in cat.purposes.values())


def phrasing_variety(bench: BenchmarkDir, emb: dict, steps: int) -> dict:
    """The abstaining probe trained on 1..4 seen purposes per (category, affordance), and a log-linear fit."""
    rows = []
    for keep in range(1, SEEN_PURPOSES_PER_LIST + 1):
        ab = abstaining_probe(bench, emb, steps, exclude=later_purposes(keep))
        best = ab["unseen_best_with_abstention_90"]
        rows.append({"purposes_per_list": keep, "n_train_queries": ab["n_train_queries"],
                     "unseen_choice_accuracy": ab["unseen_choice_accuracy"],
                     "unseen_best_target_accuracy_with_abstention_90": best and best["target_accuracy"]})
        print(f"  {keep} seen purposes per list ({ab['n_train_queries']} training queries): test_unseen choice "
              f"{ab['unseen_choice_accuracy']:.3f}, best target at abstention >= 0.9 "
              f"{best and round(best['target_accuracy'], 3)}", flush=True)
    x = np.log([r["purposes_per_list"] for r in rows])
    y = np.array([r["unseen_best_target_accuracy_with_abstention_90"] or 0.0 for r in rows])
    slope, intercept = np.polyfit(x, y, 1)
    need = float(np.exp((0.9 - intercept) / slope)) if slope > 0 else None
    return {"rows": rows, "fit": {"intercept": float(intercept), "slope_per_log_purpose": float(slope),
                                  "extrapolated_purposes_for_90": need}}


def sentence_embeddings(texts: list[str], batch: int = 256, text_path: str | None = None) -> dict[str, torch.Tensor]:
    """Text -> L2-normalised mean of the frozen token features (CompassNet's intent-match input).

    MiniLM (the default text encoder) unless `text_path` names a local transformers directory
    (text.kind: hf).
    """
    cfg = TextEncoderConfig(kind="hf", path=text_path) if text_path else TextEncoderConfig()
    return encode_texts(TextEncoder(cfg, out_dim=8), texts, batch)


def encode_texts(enc: TextEncoder, texts: list[str], batch: int = 256) -> dict[str, torch.Tensor]:
    """Text -> L2-normalised sentence embedding of `enc`'s backbone (frozen or not), in batches, no gradients."""
    out = {}
    with torch.no_grad():
        for i in range(0, len(texts), batch):
            chunk = texts[i : i + batch]
            out.update(zip(chunk, sentence_embedding(*enc.raw_features(chunk)), strict=True))
            enc._cache.clear()  # a frozen encoder caches each text's features: these are read once
    return out


def later_purposes(keep: int) -> frozenset[str]:
    """Seen purposes beyond the first `keep` of every (category, affordance), and the same share of negatives."""
    out = [p for cat in CATEGORIES.values() for pur in cat.purposes.values() for p in pur.seen[keep:]]
    negative = NEGATIVE_PURPOSES.seen
    out += negative[math.ceil(len(negative) * keep / SEEN_PURPOSES_PER_LIST):]
    return frozenset(out)


def abstaining_probe(bench: BenchmarkDir, emb: dict, steps: int, holdout: bool = False,
                     exclude: frozenset[str] = frozenset(), extra: list[dict] | tuple = ()) -> dict:
    """Linear probe over categories + none with oracle recognition, thresholded for abstention.

    holdout: as train.calibration_holdout, train without the calibration purposes and pick the threshold
    on val's queries with those purposes only. exclude: purposes left out of training (val keeps them).
    extra: more training queries (finetune_text.training_rows; their texts must be in `emb`).
    """
    held = calibration_purposes(0) if holdout else frozenset()
    train = select_queries([q for q in bench.queries if q["split"] == "train"], exclude_purposes=held | exclude)
    train = train + list(extra)
    x = torch.stack([emb[q["text"]] for q in train])
    y = torch.tensor([intent_category(q) for q in train])  # CATEGORY_INDEX, len(CATEGORY_INDEX) = "none"
    probe = torch.nn.Linear(x.shape[1], len(CATEGORY_INDEX) + 1)
    opt = torch.optim.Adam(probe.parameters(), 1e-2, weight_decay=1e-4)
    for _ in range(steps):
        opt.zero_grad()
        F.cross_entropy(probe(x), y).backward()
        opt.step()
    scored = {}
    with torch.no_grad():
        for split in ("val", "test_unseen"):
            score, right, negative = [], [], []
            rows = [q for q in bench.queries if q["split"] == split]
            for q in select_queries(rows, only_purposes=held) if holdout and split == "val" else rows:
                slots = sorted(bench.compositions[q["composition"]]["instances"], key=lambda i: i["slot"])
                p = probe(emb[q["text"]]).softmax(-1)[[CATEGORY_INDEX[i["category"]] for i in slots]]
                score.append(float(p.max()))
                negative.append(q["kind"] != "positive")
                right.append(q["kind"] == "positive" and int(p.argmax()) == q["target_instance"])
            scored[split] = tuple(np.asarray(v) for v in (score, negative, right))

    def rates(split: str, thr: float) -> dict[str, float]:
        s, neg, ok = scored[split]
        return {"target_accuracy": float((ok & (s >= thr))[~neg].mean()),
                "abstention_accuracy": float((s < thr)[neg].mean())}

    thr = choose_threshold(*scored["val"])["abstain_threshold"]  # compass-eval's rule
    curve = [(float(t), rates("test_unseen", t)) for t in np.round(np.linspace(0.01, 0.99, 99), 4)]
    ok90 = [c for c in curve if c[1]["abstention_accuracy"] >= 0.9]
    best = max(ok90, key=lambda c: c[1]["target_accuracy"]) if ok90 else None
    _, neg, ok = scored["test_unseen"]
    return {
        "classes": len(CATEGORY_INDEX) + 1,
        "calibration_holdout": holdout,
        "n_train_queries": len(train),
        "unseen_choice_accuracy": float(ok[~neg].mean()),
        "val_threshold": float(thr),
        "val_at_threshold": rates("val", thr),
        "unseen_at_val_threshold": rates("test_unseen", thr),
        "unseen_best_with_abstention_90": {"threshold": best[0], **best[1]} if best else None,
    }


def main(argv: list[str] | None = None) -> int:
    """Entry point."""
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--data", required=True, help="benchmark root (compass-dataset generate --out DIR)")
    p.add_argument("--steps", type=int, default=300, help="full-batch Adam steps of the linear probe")
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--text-path", help="a local transformers model dir to probe instead of MiniLM "
                   "(text.kind: hf), e.g. a sentence model saved with save_pretrained")
    p.add_argument("--out", help="write the figures as JSON here")
    args = p.parse_args(argv)
    torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    bench = BenchmarkDir(args.data)
    queries = [q for q in bench.queries if q["kind"] == "positive"]
    emb = sentence_embeddings(sorted({q["text"] for q in bench.queries}), text_path=args.text_path)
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
    result = {"data": str(args.data), "text_encoder": args.text_path or "minilm", "n_train_queries": len(train),
              "splits": {}}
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
    for key, holdout in (("abstaining", False), ("abstaining_holdout", True)):
        result[key] = ab = abstaining_probe(bench, emb, args.steps, holdout)
        best = ab["unseen_best_with_abstention_90"]
        print(f"abstaining probe{' (calibration hold-out)' if holdout else ''}: val threshold "
              f"{ab['val_threshold']}: test_unseen target {ab['unseen_at_val_threshold']['target_accuracy']:.3f}, "
              f"abstention {ab['unseen_at_val_threshold']['abstention_accuracy']:.3f}; best target at abstention "
              f">= 0.9 (oracle threshold): {best and round(best['target_accuracy'], 3)}", flush=True)
    print("phrasing variety (abstaining probe, fewer seen purposes per (category, affordance)):", flush=True)
    result["phrasing_variety"] = pv = phrasing_variety(bench, emb, args.steps)
    need = pv["fit"]["extrapolated_purposes_for_90"]
    print(f"  log-linear fit: {pv['fit']['slope_per_log_purpose']:.3f} per log(purposes); 90% would need about "
          f"{need and round(need, 1)} seen purposes per list (extrapolated)", flush=True)
    if EXTRA_PURPOSES:
        rephrased = training_rows(bench)[1]
        emb.update(sentence_embeddings(sorted({q["text"] for q in rephrased} - set(emb)), text_path=args.text_path))
        result["extra_purposes"] = ab = abstaining_probe(bench, emb, args.steps, extra=rephrased)
        best = ab["unseen_best_with_abstention_90"]
        print(f"abstaining probe + training-only purposes ({ab['n_train_queries']} training queries): val threshold "
              f"{ab['val_threshold']}: test_unseen target {ab['unseen_at_val_threshold']['target_accuracy']:.3f}, "
              f"abstention {ab['unseen_at_val_threshold']['abstention_accuracy']:.3f}; choice "
              f"{ab['unseen_choice_accuracy']:.3f}; best target at abstention >= 0.9 (oracle threshold): "
              f"{best and round(best['target_accuracy'], 3)}", flush=True)
    if args.out:
        Path(args.out).write_text(json.dumps(result, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
