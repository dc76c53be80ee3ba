"""Torch Dataset over a generated benchmark directory (one sample = one query on one composition) and collate.

Sample keys (numpy): points (N,3) float32 table frame metres, instance (N,) int64 0..K-1, affordance (N,)
float32 soft GT in [0,1], text, target_instance (-1 negative), negative, affordance_name, query_id,
composition_id, pair. `points_per_object` points are drawn per instance without replacement
(all of them when the instance has fewer, or when it is None); the draw depends on (seed, epoch, index)
only, so a sample is reproducible and `set_epoch` gives fresh draws per epoch. Points are shuffled so
that their order carries no instance or label information.
"""

from __future__ import annotations

import json
import os
from collections import OrderedDict
from pathlib import Path

import numpy as np
import torch
from torch.utils.data import Dataset

from compass_perception.backproject import OutlierFilter
from compass_perception.benchmark.generate import FORMAT_VERSION, SPLITS
from compass_perception.benchmark.vocabulary import CATEGORY_INDEX
from compass_perception.model.configuration_compassnet import VIEWS
from compass_perception.segmentation.geometric import GeometricConfig

#: The perception stage's view of a partial view ("perceived"): what its geometric segmenter counts as table
#: (points within plane_distance of the plane) and its per-object outlier filter, at their defaults (which
#: config/perception_node.yaml keeps), applied to the benchmark's noisy camera views so that a model trains
#: and is judged on clouds like those the stack hands it, without the flying pixels and the table band.
PERCEIVED_TABLE_BAND = GeometricConfig().plane_distance
PERCEIVED_OUTLIERS = OutlierFilter()


def perceived_subset(points: np.ndarray, instance: np.ndarray) -> np.ndarray:
    """Indices of a partial view's points (table frame, z up) that the perception stage would keep."""
    keep = []
    for k in np.unique(instance):
        idx = np.flatnonzero(instance == k)
        above = idx[points[idx, 2] >= PERCEIVED_TABLE_BAND]
        if len(above):  # an object seen only within the band keeps its points: the sample stays answerable
            idx = above[PERCEIVED_OUTLIERS.inliers(points[above].astype(np.float64))]
        keep.append(idx)
    return np.sort(np.concatenate(keep)) if keep else np.zeros(0, np.int64)


def read_jsonl(path: str | Path) -> list[dict]:
    """All records of a JSON-lines file."""
    with open(path) as f:
        return [json.loads(line) for line in f if line.strip()]


class BenchmarkDir:
    """Read access to a generated benchmark: manifest, records and per-composition arrays (lazy, cached)."""

    def __init__(self, root: str | Path, cache_size: int = 512):
        self.root = Path(root)
        mpath = self.root / "manifest.json"
        if not mpath.exists():
            raise ValueError(f"{self.root} holds no benchmark (no manifest.json); generate one with "
                             f"`compass-dataset generate --size tiny --seed 0 --out {self.root}`")
        self.manifest = json.loads(mpath.read_text())
        if self.manifest.get("format_version") != FORMAT_VERSION:
            raise ValueError(f"{mpath}: format_version {self.manifest.get('format_version')} is not "
                             f"{FORMAT_VERSION}; regenerate the benchmark")
        self.compositions = {c["id"]: c for c in read_jsonl(self.root / "compositions.jsonl")}
        self.queries = read_jsonl(self.root / "queries.jsonl")
        self.categories = json.loads((self.root / "categories.json").read_text())
        self._cache: OrderedDict[str, dict[str, np.ndarray]] = OrderedDict()
        self._cache_size = cache_size
        self._npz: dict[str, np.lib.npyio.NpzFile] = {}
        self._pid = os.getpid()
        self._perceived: dict[str, np.ndarray] = {}  # composition id -> kept indices of its partial view

    def arrays(self, composition_id: str) -> dict[str, np.ndarray]:
        """All stored arrays of one composition (see generate.py for keys and shapes)."""
        if composition_id in self._cache:
            self._cache.move_to_end(composition_id)
            return self._cache[composition_id]
        if os.getpid() != self._pid:  # zip handles must not be shared across DataLoader worker forks
            self._npz, self._pid = {}, os.getpid()
        rec = self.compositions.get(composition_id)
        if rec is None:
            raise ValueError(f"unknown composition {composition_id!r} in {self.root}")
        shard = rec["shard"]
        if shard not in self._npz:
            self._npz[shard] = np.load(self.root / shard)
        npz = self._npz[shard]
        prefix = composition_id + "/"
        out = {k[len(prefix):]: npz[k] for k in npz.files if k.startswith(prefix)}
        self._cache[composition_id] = out
        if len(self._cache) > self._cache_size:
            self._cache.popitem(last=False)
        return out

    def view(self, composition_id: str, view: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """One composition's points (N, 3), instance (N,) int64 and gt (R, N) as `view` (one of VIEWS) shows it."""
        if view not in VIEWS:
            raise ValueError(f"unknown view {view!r}; choose one of {VIEWS}")
        arr = self.arrays(composition_id)
        pre = "" if view == "full" else "pv_"
        pts, inst, gt = arr[pre + "points"], arr[pre + "instance"].astype(np.int64), arr[pre + "gt"]
        if view == "perceived":
            if composition_id not in self._perceived:
                self._perceived[composition_id] = perceived_subset(pts, inst)
            sub = self._perceived[composition_id]
            pts, inst, gt = pts[sub], inst[sub], gt[:, sub]
        return pts, inst, gt


def instance_categories(composition: dict) -> np.ndarray:
    """(K,) int64 category index (vocabulary.CATEGORY_INDEX) of each instance id (= slot) of a composition."""
    out = np.full(len(composition["instances"]), -1, np.int64)
    for inst in composition["instances"]:
        out[int(inst["slot"])] = CATEGORY_INDEX.get(inst["category"], -1)
    return out


def is_real_mesh(instance: dict) -> bool:
    """Whether a composition's instance is a real mesh (compass-dataset --real-meshes) rather than generated."""
    return str(instance.get("source", "")).startswith("real:")


def intent_category(query: dict) -> int:
    """Category index the intent asks for (CompassNet's intent_category label).

    The target's category (positives), the absent category whose purpose it names (negatives of that
    kind), or len(CATEGORIES) ("none": nothing in the library affords it).
    """
    name = query.get("target_category") or query.get("purpose_category")
    return CATEGORY_INDEX.get(name, -1) if name else len(CATEGORY_INDEX)


def query_intents(queries: list[dict]) -> tuple[list[str], list[int]]:
    """Texts and intent_category of `queries` (the intent-classifier warm start's set)."""
    return [q["text"] for q in queries], [intent_category(q) for q in queries]


def pad_categories(rows: list[np.ndarray]) -> torch.Tensor:
    """Stack per-scene instance-category rows into (S, Kmax) int64, padded with -1."""
    k = max((len(r) for r in rows), default=0)
    out = np.full((len(rows), max(k, 1)), -1, np.int64)
    for i, r in enumerate(rows):
        out[i, : len(r)] = r
    return torch.from_numpy(out)


def subsample_instances(instance: np.ndarray, per_object: int | None, rng: np.random.Generator) -> np.ndarray:
    """Indices of at most `per_object` points of each instance (all of them when None), shuffled together."""
    sel = []
    for k in np.unique(instance):
        idx = np.flatnonzero(instance == k)
        if per_object is not None and len(idx) > per_object:
            idx = rng.choice(idx, per_object, replace=False)
        sel.append(idx)
    return rng.permutation(np.concatenate(sel)) if sel else np.zeros(0, np.int64)


class CompassDataset(Dataset):
    """Queries of one split as training/evaluation samples (see the module docstring for the keys)."""

    def __init__(self, root: str | Path, split: str = "train", points_per_object: int | None = 512,
                 view: str = "full", seed: int = 0):
        if split not in SPLITS:
            raise ValueError(f"unknown split {split!r}; choose one of {SPLITS}")
        if view not in VIEWS:
            raise ValueError(f"unknown view {view!r}; choose one of {VIEWS}")
        if points_per_object is not None and points_per_object < 1:
            raise ValueError(f"points_per_object must be >= 1 or None, got {points_per_object}")
        self.bench = BenchmarkDir(root)
        self.split, self.view, self.seed = split, view, seed
        self.points_per_object = points_per_object
        self.queries = [q for q in self.bench.queries if q["split"] == split]
        if not self.queries:
            raise ValueError(f"split {split!r} of {root} has no queries")
        self.epoch = 0

    def set_epoch(self, epoch: int) -> None:
        """Change the point draws (call once per epoch for fresh subsets)."""
        self.epoch = int(epoch)

    def __len__(self) -> int:
        return len(self.queries)

    @property
    def n_queries(self) -> int:
        """Queries of the split."""
        return len(self.queries)

    def intents(self) -> tuple[list[str], list[int]]:
        """Every query's text and intent_category (CompassNet's intent-classifier warm start)."""
        return query_intents(self.queries)

    def __getitem__(self, index: int) -> dict:
        if not 0 <= index < len(self.queries):
            raise IndexError(index)
        q = self.queries[index]
        pts, inst, gt = self.bench.view(q["composition"], self.view)
        rng = np.random.default_rng([self.seed, self.epoch, index])
        sel = subsample_instances(inst, self.points_per_object, rng)
        region = q["region"]
        aff = gt[region, sel].astype(np.float32) if region >= 0 else np.zeros(len(sel), np.float32)
        return {
            "points": pts[sel].astype(np.float32),
            "instance": inst[sel],
            "affordance": aff,
            "text": q["text"],
            "target_instance": int(q["target_instance"]),
            "negative": q["kind"] == "negative",
            "affordance_name": q["affordance"],
            "query_id": q["id"],
            "composition_id": q["composition"],
            "pair": q["pair"],
            "style": q.get("style", ""),
            "target_category": q.get("target_category") or "",
            "instance_category": instance_categories(self.bench.compositions[q["composition"]]),
            "intent_category": intent_category(q),
        }


def collate(samples: list[dict]) -> dict:
    """Pad a list of samples to the longest N.

    Returns torch tensors points (B,Nmax,3) float32, instance (B,Nmax) int64 (-1 = padding),
    affordance (B,Nmax) float32 (0 on padding), lengths (B,) int64, target_instance (B,) int64,
    negative (B,) bool, instance_category (B, Kmax) int64 (-1 padded), intent_category (B,) int64, and
    lists text, affordance_name,
    query_id, composition_id, pair, style, target_category ('' on negatives).
    """
    if not samples:
        raise ValueError("collate needs at least one sample")
    b = len(samples)
    lengths = np.array([len(s["points"]) for s in samples], np.int64)
    n = int(lengths.max())
    points = np.zeros((b, n, 3), np.float32)
    instance = np.full((b, n), -1, np.int64)
    affordance = np.zeros((b, n), np.float32)
    for i, s in enumerate(samples):
        m = lengths[i]
        points[i, :m], instance[i, :m], affordance[i, :m] = s["points"], s["instance"], s["affordance"]
    return {
        "points": torch.from_numpy(points),
        "instance": torch.from_numpy(instance),
        "affordance": torch.from_numpy(affordance),
        "lengths": torch.from_numpy(lengths),
        "target_instance": torch.tensor([s["target_instance"] for s in samples], dtype=torch.int64),
        "negative": torch.tensor([s["negative"] for s in samples], dtype=torch.bool),
        "text": [s["text"] for s in samples],
        "affordance_name": [s["affordance_name"] for s in samples],
        "query_id": [s["query_id"] for s in samples],
        "composition_id": [s["composition_id"] for s in samples],
        "pair": [s["pair"] for s in samples],
        "style": [s.get("style", "") for s in samples],
        "target_category": [s.get("target_category", "") for s in samples],
        "instance_category": pad_categories([s["instance_category"] for s in samples]),
        "intent_category": torch.tensor([s["intent_category"] for s in samples], dtype=torch.int64),
    }
