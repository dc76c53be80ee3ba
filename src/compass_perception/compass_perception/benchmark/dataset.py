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
import zlib
from collections import OrderedDict
from pathlib import Path

import numpy as np
import torch
from torch.utils.data import Dataset

from compass_perception.benchmark.generate import FORMAT_VERSION, SPLITS
from compass_perception.benchmark.queries import (
    ACTION_TEMPLATES,
    HOLD_TEMPLATES,
    TRAINING_TEMPLATES,
    default_filter,
    render,
)
from compass_perception.benchmark.vocabulary import (
    CALIBRATION_NEGATIVE_PURPOSES,
    CALIBRATION_PURPOSES,
    CATEGORIES,
    CATEGORY_INDEX,
    NEGATIVE_PURPOSES,
    seen_purpose_lists,
    training_purpose_rounds,
)

VIEWS = ("full", "partial")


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


def instance_categories(composition: dict) -> np.ndarray:
    """(K,) int64 category index (vocabulary.CATEGORY_INDEX) of each instance id (= slot) of a composition."""
    out = np.full(len(composition["instances"]), -1, np.int64)
    for inst in composition["instances"]:
        out[int(inst["slot"])] = CATEGORY_INDEX.get(inst["category"], -1)
    return out


def intent_category(query: dict) -> int:
    """Category index the intent asks for (CompassNet's intent_category label).

    The target's category (positives), the absent category whose purpose it names (negatives of that
    kind), or len(CATEGORIES) ("none": nothing in the library affords it).
    """
    name = query.get("target_category") or query.get("purpose_category")
    return CATEGORY_INDEX.get(name, -1) if name else len(CATEGORY_INDEX)


def calibration_purposes(seed: int = 0) -> frozenset[str]:
    """Seen purposes held out of training so that abstention can be calibrated on unseen phrasings.

    One seen purpose of every (category, affordance) and every fourth seen negative purpose, picked by
    `seed`: about a quarter of the seen partition. val's queries with these purposes are then phrasings
    the model has never read, as test_unseen's are (train.calibration_holdout).
    """
    out = []
    for j, cat in enumerate(sorted(CATEGORIES.values(), key=lambda c: c.name)):
        for k, aff in enumerate(sorted(cat.purposes)):
            seen = cat.purposes[aff].seen
            out.append(seen[(seed + j + k) % len(seen)])
    out += NEGATIVE_PURPOSES.seen[seed % 4 :: 4]
    return frozenset(out)


class Rephraser:
    """Swaps a training query's seen purpose for another of its list, training-only purposes included.

    A seen purpose belongs to one list (a (category, affordance), or the negatives); its pool is that
    list's seen purposes plus vocabulary.EXTRA_PURPOSES (EXTRA_NEGATIVE_PURPOSES), minus `exclude`. A
    query keeps its template, prefix, suffix, scene and labels; only the purpose words change, drawn
    uniformly from the pool (the stored one included). Queries whose purpose is in no seen list (an
    unseen one) pass unchanged. train.extra_purposes.

    With `templates` (train.extra_templates) a seen query is also re-rendered around its (new) purpose
    with a template drawn from the seen ones of its style plus queries.TRAINING_TEMPLATES, between a seen
    prefix and suffix. With `more` (train.more_purposes) the pools also take the second round of
    training-only purposes (vocabulary.MORE_PURPOSES, MORE_NEGATIVE_PURPOSES), after the first.
    """

    def __init__(self, exclude: frozenset[str] = frozenset(), templates: bool = False, more: bool = False):
        self.templates = {style: (*seen["seen"], *TRAINING_TEMPLATES[style]) for style, seen in
                          (("action", ACTION_TEMPLATES), ("hold", HOLD_TEMPLATES))} if templates else None
        self.pool: dict[str, tuple[str, ...]] = {}
        rounds = training_purpose_rounds(more)
        category: dict[tuple[str, str], tuple[str, ...]] = {}
        for _, extra, _ in rounds:
            for key, purposes in extra.items():
                category[key] = category.get(key, ()) + purposes
        for seen, extra in seen_purpose_lists(category, tuple(p for _, _, negative in rounds for p in negative)):
            pool = tuple(p for p in (*seen, *extra) if p not in exclude)
            for p in seen:
                self.pool[p] = pool
        self.filter = default_filter()

    def __call__(self, query: dict, rng: np.random.Generator) -> dict:
        """`query` with a purpose drawn from its pool (a copy; the text is checked for category names)."""
        pool = self.pool.get(query.get("purpose", ""))
        if not pool:
            return query
        new = pool[int(rng.integers(len(pool)))]
        if self.templates is not None and query.get("partition") == "seen":
            templates = self.templates[query["style"]]
            template = templates[int(rng.integers(len(templates)))]
            text = render(rng, template, new, "seen")
            if not self.filter.leaks(text):
                return {**query, "purpose": new, "text": text, "template": template}
        if new == query["purpose"]:
            return query
        text = query["text"].replace(query["purpose"], new, 1)
        if text == query["text"] or self.filter.leaks(text):
            return query
        return {**query, "purpose": new, "text": text}

    def variants(self, queries: list[dict], per_query: int, seed: int = 0) -> list[dict]:
        """`per_query` rephrasings of every query (fixed by `seed`): the intent-classifier warm start's set."""
        rng = np.random.default_rng([seed, 11])
        return [self(q, rng) for q in queries for _ in range(per_query)]


class Retemplater:
    """Rewrites a query in another phrasing partition (by default calibration, which no split uses).

    The new text is a template of the query's style (action or hold) of `partition` filled with the
    query's own purpose, between that partition's prefix and suffix; scene, purpose and labels are kept.
    With train.calibration_holdout, val's held-out-purpose queries rewritten so are new to the model in
    purpose and phrasing both, as test_unseen's are (compass-eval --calibration-templates).

    With `purposes` (compass-eval --calibration-purposes) the purpose is swapped too, for one of its list's
    calibration-only purposes (vocabulary.CALIBRATION_PURPOSES, CALIBRATION_NEGATIVE_PURPOSES), which no
    training reads and other writers wrote: val's held-out purposes come from the seen partition's writer,
    and their negatives abstain more easily than test_unseen's. A query keeps its purpose where its list
    has no calibration purpose, or where the new text would name a category.
    """

    def __init__(self, partition: str = "calibration", purposes: bool = False):
        if partition not in ACTION_TEMPLATES:
            raise ValueError(f"unknown phrasing partition {partition!r}; choose one of {tuple(ACTION_TEMPLATES)}")
        self.partition = partition
        self.filter = default_filter()
        self.pool: dict[str, tuple[str, ...]] = {}
        if purposes:
            for seen, calibration in seen_purpose_lists(CALIBRATION_PURPOSES, CALIBRATION_NEGATIVE_PURPOSES):
                self.pool.update(dict.fromkeys(seen, calibration))

    def __call__(self, query: dict, rng: np.random.Generator | None = None) -> dict:
        """`query` (a copy) phrased by a template of `partition`.

        The draw depends on the query id only, not on `rng` (left undrawn), so a rewritten sample keeps
        the points it has as stored and the same phrasing every epoch.
        """
        rng = np.random.default_rng([zlib.crc32(query["id"].encode()), 7])
        templates = (HOLD_TEMPLATES if query["style"] == "hold" else ACTION_TEMPLATES)[self.partition]
        template = templates[int(rng.integers(len(templates)))]
        pool = self.pool.get(query["purpose"], ())
        if pool:
            purpose = pool[int(rng.integers(len(pool)))]
            text = render(rng, template, purpose, self.partition)
            if not self.filter.leaks(text):
                return {**query, "text": text, "template": template, "partition": self.partition, "purpose": purpose}
        text = render(rng, template, query["purpose"], self.partition)
        self.filter.check(text)
        return {**query, "text": text, "template": template, "partition": self.partition}


def select_queries(queries: list[dict], exclude_purposes: frozenset[str] = frozenset(),
                   only_purposes: frozenset[str] | None = None) -> list[dict]:
    """Queries whose purpose is not in `exclude_purposes` and, when given, is in `only_purposes`."""
    return [q for q in queries if q.get("purpose") not in exclude_purposes
            and (only_purposes is None or q.get("purpose") in only_purposes)]


#: Rephrasings per query added to intents() when a rephraser is set.
REPHRASED_VARIANTS = 2


def query_intents(queries: list[dict], rephraser: Rephraser | None = None,
                  seed: int = 0) -> tuple[list[str], list[int]]:
    """Texts and intent_category of `queries`, plus REPHRASED_VARIANTS rephrasings each with a rephraser."""
    qs = list(queries)
    if rephraser is not None:
        qs += rephraser.variants(qs, REPHRASED_VARIANTS, seed)
    return [q["text"] for q in qs], [intent_category(q) for q in qs]


def pad_categories(rows: list[np.ndarray]) -> torch.Tensor:
    """Stack per-scene instance-category rows into (S, Kmax) int64, padded with -1."""
    k = max((len(r) for r in rows), default=0)
    out = np.full((len(rows), max(k, 1)), -1, np.int64)
    for i, r in enumerate(rows):
        out[i, : len(r)] = r
    return torch.from_numpy(out)


class CompassDataset(Dataset):
    """Queries of one split as training/evaluation samples (see the module docstring for the keys)."""

    def __init__(self, root: str | Path, split: str = "train", points_per_object: int | None = 512,
                 view: str = "full", seed: int = 0, exclude_purposes: frozenset[str] = frozenset(),
                 only_purposes: frozenset[str] | None = None, rephraser: Rephraser | None = None):
        if split not in SPLITS:
            raise ValueError(f"unknown split {split!r}; choose one of {SPLITS}")
        if view not in VIEWS:
            raise ValueError(f"unknown view {view!r}; choose one of {VIEWS}")
        if points_per_object is not None and points_per_object < 1:
            raise ValueError(f"points_per_object must be >= 1 or None, got {points_per_object}")
        self.bench = BenchmarkDir(root)
        self.split, self.view, self.seed = split, view, seed
        self.points_per_object = points_per_object
        self.queries = select_queries([q for q in self.bench.queries if q["split"] == split],
                                      exclude_purposes, only_purposes)
        if not self.queries:
            raise ValueError(f"split {split!r} of {root} has no queries" + (" with the selected purposes"
                             if exclude_purposes or only_purposes is not None else ""))
        self.rephraser = rephraser
        self.epoch = 0

    def set_epoch(self, epoch: int) -> None:
        """Change the point draws (call once per epoch for fresh subsets)."""
        self.epoch = int(epoch)

    def __len__(self) -> int:
        return len(self.queries)

    @property
    def n_queries(self) -> int:
        """Queries of the split after the purpose exclusion (rephrasings not counted)."""
        return len(self.queries)

    def intents(self) -> tuple[list[str], list[int]]:
        """Every query's text and intent_category (CompassNet's intent-classifier warm start).

        With a rephraser, also REPHRASED_VARIANTS rephrasings of every query.
        """
        return query_intents(self.queries, self.rephraser, self.seed)

    def __getitem__(self, index: int) -> dict:
        if not 0 <= index < len(self.queries):
            raise IndexError(index)
        q = self.queries[index]
        arr = self.bench.arrays(q["composition"])
        pre = "" if self.view == "full" else "pv_"
        pts, inst, gt = arr[pre + "points"], arr[pre + "instance"].astype(np.int64), arr[pre + "gt"]
        rng = np.random.default_rng([self.seed, self.epoch, index])
        if self.rephraser is not None:
            q = self.rephraser(q, rng)
        sel = []
        for k in np.unique(inst):
            idx = np.flatnonzero(inst == k)
            if self.points_per_object is not None and len(idx) > self.points_per_object:
                idx = rng.choice(idx, self.points_per_object, replace=False)
            sel.append(idx)
        sel = rng.permutation(np.concatenate(sel)) if sel else np.zeros(0, np.int64)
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
            "instance_category": instance_categories(self.bench.compositions[q["composition"]]),
            "intent_category": intent_category(q),
        }


def collate(samples: list[dict]) -> dict:
    """Pad a list of samples to the longest N.

    Returns torch tensors points (B,Nmax,3) float32, instance (B,Nmax) int64 (-1 = padding),
    affordance (B,Nmax) float32 (0 on padding), lengths (B,) int64, target_instance (B,) int64,
    negative (B,) bool, instance_category (B, Kmax) int64 (-1 padded), intent_category (B,) int64, and
    lists text, affordance_name,
    query_id, composition_id, pair.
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
        "instance_category": pad_categories([s["instance_category"] for s in samples]),
        "intent_category": torch.tensor([s["intent_category"] for s in samples], dtype=torch.int64),
    }
