"""Multi-query training batches: several queries of one composition share one point draw.

The point encoder is the expensive part of CompassNet and does not depend on the query, so a batch of
S compositions x Q queries runs it S times and ICI + heads S*Q times (batch key SCENE_INDEX). Samples
follow the benchmark's conventions (compass_perception.benchmark.dataset): `points_per_object` points
drawn per instance, shuffled, draws fixed by (seed, epoch, index).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch
from torch.utils.data import Dataset

from compass_perception.benchmark.dataset import (
    BenchmarkDir,
    instance_categories,
    intent_category,
    pad_categories,
    query_intents,
    subsample_instances,
)
from compass_perception.model.modeling_compassnet import (
    AFFORDANCE,
    INSTANCE,
    INSTANCE_CATEGORY,
    INTENT_CATEGORY,
    LENGTHS,
    NEGATIVE,
    POINTS,
    SCENE_INDEX,
    TARGET_INSTANCE,
    TEXT,
)
from compass_perception.training.intent_bank import IntentBank


def stretch_instances(points: np.ndarray, instance: np.ndarray, rng: np.random.Generator, scale: float,
                      jitter: float) -> np.ndarray:
    """Points (N, 3) with each instance stretched about its centroid, plus Gaussian jitter (a new array).

    Per instance: a random rotation R (QR of a Gaussian matrix) and factors f uniform in [1 - scale,
    1 + scale], p' = c + (p - c) R diag(f) R^T; then every point moves by N(0, jitter^2) per coordinate.
    Labels are per point, so the ground truth holds as it is.
    """
    out = points.astype(np.float64, copy=True)
    for k in np.unique(instance):
        idx = np.flatnonzero(instance == k)
        q, r = np.linalg.qr(rng.normal(size=(3, 3)))
        q *= np.sign(np.diag(r))  # a uniformly random orthogonal matrix
        stretch = (q * rng.uniform(1.0 - scale, 1.0 + scale, 3)) @ q.T
        centre = out[idx].mean(axis=0)
        out[idx] = centre + (out[idx] - centre) @ stretch
    if jitter > 0:
        out += rng.normal(0.0, jitter, out.shape)
    return out.astype(points.dtype)


class CompositionQueries(Dataset):
    """One item = one composition of `split` with up to `queries` of its queries (a fresh subset per epoch)."""

    def __init__(self, root: str | Path, split: str, points_per_object: int = 512, queries: int = 8,
                 view: str = "full", seed: int = 0, bank: IntentBank | None = None, augment_scale: float = 0.0,
                 augment_jitter: float = 0.0):
        if queries < 1:
            raise ValueError("queries per composition must be >= 1")
        self.bench = BenchmarkDir(root)
        self.split, self.points_per_object, self.queries = split, points_per_object, queries
        self.view, self.seed = view, seed
        by_comp: dict[str, list[dict]] = {}
        for q in self.bench.queries:
            if q["split"] == split:
                by_comp.setdefault(q["composition"], []).append(q)
        if not by_comp:
            raise ValueError(f"split {split!r} of {root} has no queries")
        self.compositions = sorted(by_comp)
        self.by_comp = by_comp
        self.bank = bank
        self.augment_scale, self.augment_jitter = float(augment_scale), float(augment_jitter)
        self.epoch = 0

    def set_epoch(self, epoch: int) -> None:
        """Fresh point draws and query subsets."""
        self.epoch = int(epoch)

    @property
    def n_queries(self) -> int:
        """Queries of the split."""
        return sum(len(qs) for qs in self.by_comp.values())

    def intents(self) -> tuple[list[str], list[int]]:
        """Every query's text and intent_category (the intent classifier's warm start), the bank's texts last."""
        texts, labels = query_intents([q for comp in self.by_comp.values() for q in comp])
        if self.bank is not None:
            more_texts, more_labels = self.bank.intents()
            texts, labels = texts + more_texts, labels + more_labels
        return texts, labels

    def __len__(self) -> int:
        return len(self.compositions)

    def __getitem__(self, index: int) -> dict:
        cid = self.compositions[index]
        pts, inst, gt = self.bench.view(cid, self.view)
        rng = np.random.default_rng([self.seed, self.epoch, index, 7])
        sel = subsample_instances(inst, self.points_per_object, rng)
        qs = self.by_comp[cid]
        pick = rng.choice(len(qs), min(self.queries, len(qs)), replace=False)
        queries = [qs[i] for i in pick]
        aff = np.stack([
            gt[q["region"], sel].astype(np.float32) if q["region"] >= 0 else np.zeros(len(sel), np.float32)
            for q in queries
        ])
        points = pts[sel].astype(np.float32)
        if self.augment_scale > 0 or self.augment_jitter > 0:
            points = stretch_instances(points, inst[sel], rng, self.augment_scale, self.augment_jitter)
        return {
            "points": points,
            "instance": inst[sel],
            "affordance": aff,
            "text": [q["text"] if self.bank is None else self.bank.text(q, rng) for q in queries],
            "target_instance": [int(q["target_instance"]) for q in queries],
            "negative": [q["kind"] == "negative" for q in queries],
            "affordance_name": [q["affordance"] for q in queries],
            "instance_category": instance_categories(self.bench.compositions[cid]),
            "intent_category": [intent_category(q) for q in queries],
        }


def collate_multi(samples: list[dict]) -> dict:
    """Pad S compositions to the longest N; flatten their queries (Q rows) with SCENE_INDEX (Q,)."""
    s = len(samples)
    n = max(len(x["points"]) for x in samples)
    points = torch.zeros(s, n, 3)
    inst = torch.full((s, n), -1, dtype=torch.long)
    rows, scene, lengths = [], [], []
    for i, x in enumerate(samples):
        m = len(x["points"])
        points[i, :m] = torch.from_numpy(x["points"])
        inst[i, :m] = torch.from_numpy(x["instance"])
        for a in x["affordance"]:
            row = torch.zeros(n)
            row[:m] = torch.from_numpy(a)
            rows.append(row)
            scene.append(i)
            lengths.append(m)
    return {
        POINTS: points,
        INSTANCE: inst,
        SCENE_INDEX: torch.tensor(scene, dtype=torch.long),
        AFFORDANCE: torch.stack(rows),
        LENGTHS: torch.tensor(lengths),
        TEXT: [t for x in samples for t in x["text"]],
        TARGET_INSTANCE: torch.tensor([t for x in samples for t in x["target_instance"]], dtype=torch.long),
        NEGATIVE: torch.tensor([v for x in samples for v in x["negative"]], dtype=torch.bool),
        "affordance_name": [a for x in samples for a in x["affordance_name"]],
        INSTANCE_CATEGORY: pad_categories([x["instance_category"] for x in samples]),
        INTENT_CATEGORY: torch.tensor([c for x in samples for c in x["intent_category"]], dtype=torch.long),
    }
