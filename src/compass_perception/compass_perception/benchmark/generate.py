"""Benchmark generation: composition plans, per-composition geometry and queries, and the on-disk format.

On disk (FORMAT_VERSION 1), in DIR:
  manifest.json       format version, size, seed, settings, counts (per split), shards, timing
  categories.json     affordances, every category (names + synonyms used by the leak filter, parts with
                      affordances, scene), confusing pairs
  compositions.jsonl  one composition a line: id, split, pair, affordance, scene, shard, instances
                      [{slot, category, role, scale, yaw, xy, parts, n_points, n_partial}], regions
  queries.jsonl       one query a line: id, composition, split, text, affordance, target_instance (-1 for
                      a negative), kind ("positive"/"negative"), region (index into the composition's
                      regions, -1 for a negative), target_category, target_parts, purpose, template, ...
  shards/shard_NNNNN.npz  per composition `<cid>/<key>` arrays:
      points (P,3) float16 (table frame, metres, z up), instance (P,) uint8, part (P,) uint8,
      gt (R,P) float16 soft GT of each region, region_instance (R,) int16, region_affordance (R,) int16,
      pv_points (Q,3) float16, pv_instance (Q,) uint8, pv_part (Q,) uint8, pv_gt (R,Q) float16,
      camera (4,4) float32 camera-to-table (OpenCV axes), intrinsics (4,) float32 fx fy cx cy,
      poses (K,4,4) float32 object-to-table.
Every composition is made from its own random streams default_rng([seed, index, stream]) (stream 0:
scene and full-surface samples, 1: partial view, 2: queries), so the result does not depend on the
number of workers, and changing how views or queries are drawn leaves the scenes unchanged.
"""

from __future__ import annotations

import json
import multiprocessing as mp
import os
import shutil
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
from tqdm import tqdm

from compass_perception.benchmark.meshes import Mesh, build_object
from compass_perception.benchmark.meshes.primitives import subdivide
from compass_perception.benchmark.queries import NameLeakFilter, QuerySampler
from compass_perception.benchmark.real_objects import DEFAULT_ANNOTATIONS, RealLibrary
from compass_perception.benchmark.render import FOV_DEG, IMAGE_HEIGHT, IMAGE_WIDTH, render_partial
from compass_perception.benchmark.sampling import (
    BAND,
    MIN_POINTS_PER_PART,
    SIGMA_MAX,
    SIGMA_MIN,
    SIGMA_REL,
    footprint_radius,
    place,
    pose_matrix,
    sample_surface,
    soft_labels,
    soft_sigma,
)
from compass_perception.benchmark.sensor_noise import apply_sensor_noise
from compass_perception.benchmark.vocabulary import (
    AFFORDANCE_INDEX,
    AFFORDANCES,
    CATEGORIES,
    CONFUSING_PAIRS,
    PAIRS_BY_NAME,
)

FORMAT_VERSION = 1
SPLITS = ("train", "val", "test_seen", "test_unseen")
SPLIT_FRACTIONS = (0.7, 0.1, 0.1, 0.1)
#: Phrasing partition of each split: only test_unseen uses the unseen templates and purposes.
SPLIT_PARTITION = {"train": "seen", "val": "seen", "test_seen": "seen", "test_unseen": "unseen"}


@dataclass(frozen=True)
class SizeConfig:
    """How much to generate: compositions, points, queries per composition (see QuerySampler.sample)."""

    compositions: int
    points_per_object: int = 2048
    max_partial_per_object: int = 2048
    n_action: int = 3
    n_hold: int = 2
    n_distractor: int = 2
    min_negative: int = 2
    total_queries: int = 14
    shard_size: int = 256
    #: Strength of the smooth random deformation of every train-split instance (see jitter_shape); 0: none.
    shape_jitter: float = 0.0
    #: Largest end rise (fraction of the length) of train-split flat procedural objects (bend_flat); 0: none.
    flat_bend: float = 0.0


SIZES: dict[str, SizeConfig] = {
    "tiny": SizeConfig(compositions=40, points_per_object=1024, max_partial_per_object=1024, shard_size=16),
    "small": SizeConfig(compositions=2000, n_distractor=1, total_queries=12),
    "full": SizeConfig(compositions=6600),
}


@dataclass(frozen=True)
class RealConfig:
    """Real meshes in a benchmark (benchmark/real_objects.py): which folder, annotation file and split.

    Every instance whose category has real objects in `split` is a real one with probability `fraction`;
    with `only`, every instance is real and compositions use only pairs and distractors that real objects
    of the split can fill (the held-out real benchmark). `sensor_noise` puts a depth camera's errors on
    the partial views (benchmark/sensor_noise.py).
    """

    root: str
    split: str = "train"
    fraction: float = 0.5
    only: bool = False
    annotations: str = str(DEFAULT_ANNOTATIONS)
    sensor_noise: bool = True

    def __post_init__(self):
        if not 0.0 <= self.fraction <= 1.0:
            raise ValueError(f"real fraction must be in [0, 1], got {self.fraction}")


_LIBRARIES: dict[tuple[str, str, str], RealLibrary] = {}  # per process, filled on first use


def real_library(real: RealConfig) -> RealLibrary:
    """The (cached) library of `real`'s folder, split and annotation file."""
    key = (real.root, real.split, real.annotations)
    if key not in _LIBRARIES:
        _LIBRARIES[key] = RealLibrary(real.root, real.split, real.annotations)
    return _LIBRARIES[key]


def real_pairs(library: RealLibrary) -> list[str]:
    """Names of the confusing pairs whose two categories both have real objects in `library`."""
    have = library.categories
    return [p.name for p in CONFUSING_PAIRS if p.a in have and p.b in have]


@dataclass(frozen=True)
class Plan:
    """What the main process decides for composition `index` before a worker builds it."""

    index: int
    seed: int
    pair: str
    split: str


def make_plans(n: int, seed: int, pair_names: list[str] | None = None,
               fractions: tuple[float, ...] = SPLIT_FRACTIONS) -> list[Plan]:
    """Balanced pair cycle and split assignment for `n` compositions (deterministic from `seed`).

    `pair_names` restricts the cycle (default: every confusing pair); `fractions` are the splits' shares.
    """
    rng = np.random.default_rng([seed, 7919])
    names = pair_names if pair_names is not None else [p.name for p in CONFUSING_PAIRS]
    if not names:
        raise ValueError("no confusing pair to compose")
    pairs = []
    while len(pairs) < n:
        order = rng.permutation(len(names))
        pairs.extend(names[i] for i in order)
    counts = np.floor(np.array(fractions) * n).astype(int)
    big = int(np.argmax(fractions))  # the rounding remainder goes to the largest share, never to a 0 one
    counts[big] += n - counts.sum()
    for i in range(len(counts)):  # every split with a share non-empty when n allows
        if i != big and counts[i] == 0 and fractions[i] > 0 and counts[big] > 1:
            counts[i] += 1
            counts[big] -= 1
    splits = np.repeat(np.arange(len(SPLITS)), counts)
    splits = splits[rng.permutation(n)]
    return [Plan(i, seed, pairs[i], SPLITS[splits[i]]) for i in range(n)]


def _choose_distractors(rng: np.random.Generator, pair_name: str, k: int,
                        allowed: set[str] | None = None) -> list[str]:
    pair = PAIRS_BY_NAME[pair_name]
    scene = "room" if "room" in (CATEGORIES[pair.a].scene, CATEGORIES[pair.b].scene) else "table"
    pool = [c for c in CATEGORIES.values()
            if c.name not in (pair.a, pair.b) and pair.affordance not in c.affordances
            and (allowed is None or c.name in allowed)]
    same = [c.name for c in pool if c.scene == scene]
    other = [c.name for c in pool if c.scene != scene]
    out: list[str] = []
    while len(out) < k:
        src = same if (rng.random() < 0.8 or not other) else other
        cand = [c for c in src if c not in out]
        if not cand:
            break
        out.append(cand[rng.integers(len(cand))])
    return out


@dataclass
class SceneLayout:
    """The objects of one composition placed on the table (z = 0, z up), before any sampling.

    world[k] is instance k's list of part meshes (in CATEGORIES[categories[k]].parts order) in the table
    frame; poses (K, 4, 4) map each object's own frame to the table. `rng` is the scene random stream,
    positioned after the layout draws (surface sampling continues from it).
    """

    categories: list[str]
    roles: list[str]
    sources: list[str]
    world: list[list[Mesh]]
    poses: np.ndarray
    scales: np.ndarray
    yaws: np.ndarray
    xy: np.ndarray
    radii: np.ndarray
    scene_scale: str
    rng: np.random.Generator


def jitter_shape(parts: list[Mesh], strength: float, rng: np.random.Generator) -> list[Mesh]:
    """One smooth random deformation of an object (all its parts alike), resting on z=0 and centred in xy.

    Per-axis scales in [1 - s, 1 + s] (s = strength), a taper of the horizontal section with height of up to
    ±s and a shear of the top of up to s/4 of the height: other proportions of the same shape, so a few
    meshes per category stand for many. Part labels are kept (vertices move, faces do not change).
    """
    if strength <= 0:
        return parts
    v = np.concatenate([m.v for m in parts])
    lo, hi = v.min(0), v.max(0)
    h = max(float(hi[2] - lo[2]), 1e-6)
    scale = rng.uniform(1 - strength, 1 + strength, 3)
    taper = rng.uniform(-strength, strength)
    shear = rng.uniform(-strength / 4, strength / 4, 2)
    out = []
    for m in parts:
        t = (m.v[:, 2] - lo[2]) / h  # 0 at the base, 1 at the top
        xy = m.v[:, :2] * scale[:2] * (1 + taper * (t - 0.5))[:, None] + np.outer(t, shear) * h
        out.append(Mesh(np.column_stack([xy, m.v[:, 2] * scale[2]]), m.f))
    return out


#: bend_flat changes objects at most this tall (m) and at most FLAT_RATIO of their length tall ...
THIN_HEIGHT = 0.018
FLAT_RATIO = 0.3
#: ... and thickens them to at most this height (m)
THICK_HEIGHT = 0.02


def bend_flat(parts: list[Mesh], strength: float, rng: np.random.Generator) -> list[Mesh]:
    """A thin, flat object (cutlery, pliers, a wrench, scissors) made thicker and bowed, as real ones are.

    A real fork, spoon or wrench lying on a table touches it near the middle and rises at its ends (a
    fork's handle by 1-2 cm), and real handles are thicker than a generator's flat plates: the stack's
    perception drops points within a few millimetres of the table, so a plate-thin shape loses almost all
    of its points where the real object keeps many. The height h is scaled by U(1, f) with f = min(1 + 10 s,
    THICK_HEIGHT / h) (never above 2 cm); then z rises quadratically from a contact point c ~ U(0.3, 0.7)
    along the long axis (the principal axis of the horizontal coordinates) to a0 * L and a1 * L at the
    ends, a0, a1 ~ U(0, s). Objects taller than THIN_HEIGHT or FLAT_RATIO of their length are returned
    unchanged. Meshes are subdivided first (edges <= L/12), so a one-box handle bends smoothly; part labels
    are kept.
    """
    if strength <= 0:
        return parts
    v = np.concatenate([m.v for m in parts])
    xy = v[:, :2] - v[:, :2].mean(0)
    _, vecs = np.linalg.eigh(xy.T @ xy)
    u = xy @ vecs[:, 1]
    length, height = float(u.max() - u.min()), float(v[:, 2].max() - v[:, 2].min())
    if length <= 0 or height > min(THIN_HEIGHT, FLAT_RATIO * length):
        return parts
    thick = rng.uniform(1.0, max(1.0, min(1.0 + 10 * strength, THICK_HEIGHT / max(height, 1e-4))))
    c = rng.uniform(0.3, 0.7)
    a0, a1 = rng.uniform(0.0, strength, 2)
    centre, axis, lo = v[:, :2].mean(0), vecs[:, 1], float(u.min())
    out = []
    for m in parts:
        m = subdivide(m, length / 12)
        t = ((m.v[:, :2] - centre) @ axis - lo) / length  # 0..1 along the long axis
        rise = length * np.where(t < c, a0 * ((c - t) / c) ** 2, a1 * ((t - c) / (1 - c)) ** 2)
        out.append(Mesh(np.column_stack([m.v[:, :2], m.v[:, 2] * thick + rise]), m.f))
    drop = min(float(m.v[:, 2].min()) for m in out) - float(v[:, 2].min())  # rest on the table again
    return [Mesh(m.v - [0.0, 0.0, drop], m.f) for m in out]


def compose_scene(plan: Plan, real: RealConfig | None = None, jitter: float = 0.0,
                  bend: float = 0.0) -> SceneLayout:
    """Choose distractors, slot order, shapes, scales, yaws and placement of composition `plan`.

    With `real`, instances come from its library as RealConfig says (their source is "real:<id>", else
    "procedural"); without it the draws are exactly those of the procedural benchmark. `jitter` > 0
    deforms every instance (jitter_shape) with draws of their own, so the other draws do not change;
    `bend` > 0 thickens and bows the flat procedural ones (bend_flat), again with draws of their own.
    """
    rng = np.random.default_rng([plan.seed, plan.index, 0])
    pair = PAIRS_BY_NAME[plan.pair]
    library = real_library(real) if real is not None else None
    allowed = library.categories if real is not None and real.only else None
    distractors = _choose_distractors(rng, plan.pair, int(rng.integers(0, 3)), allowed)
    cats = [pair.a, pair.b, *distractors]
    roles = ["pair", "pair"] + ["distractor"] * len(distractors)
    order = rng.permutation(len(cats))  # slot order: no position shortcut for the pair members
    cats = [cats[i] for i in order]
    roles = [roles[i] for i in order]

    objs, sources = [], []
    for c in cats:
        if library is not None and c in library.categories and (real.only or rng.random() < real.fraction):
            oid, parts = library.draw(c, rng)
            sources.append(f"real:{oid}")
        else:
            parts = build_object(c, rng)
            sources.append("procedural")
        names = list(CATEGORIES[c].parts)
        objs.append([parts[n] for n in names])
    if jitter > 0:
        rng_shape = np.random.default_rng([plan.seed, plan.index, 3])
        objs = [jitter_shape(o, jitter, rng_shape) for o in objs]
    if bend > 0:  # procedural flat objects only: real ones already have their own shape
        rng_bend = np.random.default_rng([plan.seed, plan.index, 4])
        objs = [bend_flat(o, bend, rng_bend) if src == "procedural" else o
                for o, src in zip(objs, sources, strict=True)]
    scales = rng.uniform(0.9, 1.1, size=len(cats))
    if library is not None:  # a real object keeps its own size, up to 5%
        scales = np.where([s != "procedural" for s in sources], 1.0 + (scales - 1.0) / 2, scales)
    yaws = rng.uniform(0, 2 * np.pi, size=len(cats))
    radii = np.array([footprint_radius(o) * s for o, s in zip(objs, scales, strict=True)])
    scene_scale = "room" if any(CATEGORIES[c].scene == "room" for c in cats) else "table"
    xy = place(list(radii), rng, gap=0.05 if scene_scale == "room" else 0.02)
    poses = np.stack([pose_matrix(s, y, p) for s, y, p in zip(scales, yaws, xy, strict=True)])
    world = [[Mesh(m.v @ T[:3, :3].T + T[:3, 3], m.f) for m in o] for o, T in zip(objs, poses, strict=True)]
    return SceneLayout(cats, roles, sources, world, poses, scales, yaws, xy, radii, scene_scale, rng)


def build_composition(plan: Plan, cfg: SizeConfig,
                      real: RealConfig | None = None) -> tuple[dict[str, np.ndarray], dict, list[dict], int]:
    """Geometry, labels and queries of one composition: (arrays, composition record, queries, rejects).

    Only train-split compositions are deformed by cfg.shape_jitter and cfg.flat_bend: validation and tests
    keep the shapes.
    """
    train = plan.split == "train"
    layout = compose_scene(plan, real, cfg.shape_jitter if train else 0.0, cfg.flat_bend if train else 0.0)
    rng = layout.rng
    rng_view = np.random.default_rng([plan.seed, plan.index, 1])
    rng_query = np.random.default_rng([plan.seed, plan.index, 2])
    pair = PAIRS_BY_NAME[plan.pair]
    cid = f"c{plan.index:06d}"
    cats, roles, world, poses = layout.categories, layout.roles, layout.world, layout.poses
    scales, yaws, xy, radii, scene_scale = layout.scales, layout.yaws, layout.xy, layout.radii, layout.scene_scale

    pts, inst, part = [], [], []
    for k, o in enumerate(world):
        p, lab = sample_surface(o, cfg.points_per_object, rng)
        pts.append(p)
        inst.append(np.full(len(p), k))
        part.append(lab)
    pts, inst, part = np.concatenate(pts), np.concatenate(inst), np.concatenate(part)
    heights = np.array([max(m.v[:, 2].max() for m in o) for o in world])
    pv = render_partial(world, rng_view, xy, radii, heights)
    if real is not None and real.sensor_noise:
        pv, _ = apply_sensor_noise(pv, rng_view)
    keep = []
    for k in range(len(cats)):
        idx = np.flatnonzero(pv.instance == k)
        if len(idx) > cfg.max_partial_per_object:
            idx = np.sort(rng_view.choice(idx, cfg.max_partial_per_object, replace=False))
        keep.append(idx)
    keep = np.concatenate(keep)
    pv_pts, pv_inst, pv_part = pv.points[keep], pv.instance[keep], pv.part[keep]

    regions, gt, pv_gt = [], [], []
    for k, c in enumerate(cats):
        cat = CATEGORIES[c]
        names = list(cat.parts)
        allv = np.concatenate([m.v for m in world[k]])
        sigma = soft_sigma(float(np.linalg.norm(allv.max(0) - allv.min(0))))
        for a in cat.affordances:
            idx_parts = [names.index(p) for p in cat.parts_with(a)]
            region = Mesh.concat([world[k][i] for i in idx_parts])
            g = np.zeros(len(pts), np.float32)
            sel = inst == k
            g[sel] = soft_labels(region, pts[sel], np.isin(part[sel], idx_parts), sigma)
            gp = np.zeros(len(pv_pts), np.float32)
            selp = pv_inst == k
            gp[selp] = soft_labels(region, pv_pts[selp], np.isin(pv_part[selp], idx_parts), sigma)
            regions.append({"instance": k, "affordance": a, "parts": list(cat.parts_with(a)),
                            "sigma": round(sigma, 5)})
            gt.append(g)
            pv_gt.append(gp)

    sampler = QuerySampler()
    partition = SPLIT_PARTITION[plan.split]
    specs = sampler.sample(rng_query, pair, cats, partition, cfg.n_action, cfg.n_hold, cfg.n_distractor,
                           cfg.min_negative, cfg.total_queries)
    region_of = {(r["instance"], r["affordance"]): i for i, r in enumerate(regions)}
    queries = []
    for q in specs:
        rid = -1 if q.kind == "negative" else region_of[(q.target_instance, q.affordance)]
        queries.append({
            "composition": cid, "split": plan.split, "text": q.text, "affordance": q.affordance,
            "target_instance": q.target_instance, "kind": q.kind, "region": rid,
            "target_category": q.target_category,
            "target_parts": regions[rid]["parts"] if rid >= 0 else [],
            "pair": plan.pair, "source": q.source, "style": q.style, "partition": partition,
            "purpose": q.purpose, "purpose_category": q.purpose_category, "template": q.template,
        })

    arrays = {
        "points": pts.astype(np.float16), "instance": inst.astype(np.uint8), "part": part.astype(np.uint8),
        "gt": np.stack(gt).astype(np.float16),
        "region_instance": np.array([r["instance"] for r in regions], np.int16),
        "region_affordance": np.array([AFFORDANCE_INDEX[r["affordance"]] for r in regions], np.int16),
        "pv_points": pv_pts.astype(np.float16), "pv_instance": pv_inst.astype(np.uint8),
        "pv_part": pv_part.astype(np.uint8), "pv_gt": np.stack(pv_gt).astype(np.float16),
        "camera": pv.camera.astype(np.float32), "intrinsics": pv.intrinsics.astype(np.float32),
        "poses": poses.astype(np.float32),
    }
    record = {
        "id": cid, "split": plan.split, "pair": plan.pair, "affordance": pair.affordance, "scene": scene_scale,
        "instances": [
            {"slot": k, "category": c, "role": r, "scale": round(float(scales[k]), 4),
             "yaw": round(float(yaws[k]), 4), "xy": [round(float(v), 4) for v in xy[k]],
             "parts": list(CATEGORIES[c].parts), "n_points": int((inst == k).sum()),
             "n_partial": int((pv_inst == k).sum()), "source": layout.sources[k]}
            for k, (c, r) in enumerate(zip(cats, roles, strict=True))
        ],
        "regions": regions,
        "n_queries": len(queries),
    }
    return arrays, record, queries, sampler.rejected


def _worker(args):
    plan, cfg, real = args
    return build_composition(plan, cfg, real)


def categories_document() -> dict:
    """The categories.json content (what the name-leak filter and the tools read)."""
    return {
        "format_version": FORMAT_VERSION,
        "affordances": list(AFFORDANCES),
        "categories": [
            {"name": c.name, "names": list(c.names), "synonyms": list(c.synonyms),
             "parts": {p: list(a) for p, a in c.parts.items()}, "affordances": list(c.affordances),
             "hold_affordance": c.hold_affordance, "scene": c.scene, "primary": list(c.primary)}
            for c in CATEGORIES.values()
        ],
        "pairs": [{"name": p.name, "a": p.a, "b": p.b, "affordance": p.affordance} for p in CONFUSING_PAIRS],
    }


def split_stats(compositions: list[dict], queries: list[dict]) -> dict:
    """Counts per split: compositions, queries, negatives, pairs, categories, affordances."""
    out = {}
    for s in SPLITS:
        comps = [c for c in compositions if c["split"] == s]
        qs = [q for q in queries if q["split"] == s]
        neg = sum(q["kind"] == "negative" for q in qs)
        out[s] = {
            "compositions": len(comps), "queries": len(qs), "negatives": neg,
            "negative_fraction": round(neg / len(qs), 4) if qs else 0.0,
            "pairs": len({c["pair"] for c in comps}),
            "categories": len({i["category"] for c in comps for i in c["instances"]}),
            "affordances": len({q["affordance"] for q in qs if q["kind"] == "positive"}),
        }
    return out


#: What generate() writes into its output folder; a folder holding anything else is never replaced.
OUTPUT_ENTRIES = frozenset({"manifest.json", "categories.json", "compositions.jsonl", "queries.jsonl", "shards"})
#: Split shares of a benchmark made only of held-out real objects: seen and unseen phrasings, half each.
REAL_ONLY_FRACTIONS = (0.0, 0.0, 0.5, 0.5)


def _check_output(final: Path) -> None:
    """Refuse an output folder that holds anything generate() did not write."""
    if not final.exists():
        return
    if not final.is_dir():
        raise ValueError(f"{final} exists and is not a directory")
    entries = {p.name for p in final.iterdir()}
    if not entries:
        return
    if "manifest.json" not in entries:
        raise ValueError(f"{final} exists, is not empty and holds no benchmark: refusing to overwrite it")
    foreign = sorted(entries - OUTPUT_ENTRIES)
    if foreign:
        raise ValueError(f"{final} holds a benchmark and files it did not write ({', '.join(foreign[:5])}): "
                         "refusing to replace it; move them or choose another --out")


def publish(partial: Path, final: Path) -> None:
    """Swap a finished benchmark folder in for `final`, so readers never see a half-written one."""
    if final.exists():
        stale = final.with_name(f".{final.name}.old")
        if stale.exists():
            shutil.rmtree(stale)
        os.replace(final, stale)
        os.replace(partial, final)
        shutil.rmtree(stale)
    else:
        os.replace(partial, final)


def generate(size: str, seed: int, out: str | Path, workers: int | None = None, progress: bool = True,
             compositions: int | None = None, real: RealConfig | None = None, shape_jitter: float = 0.0,
             flat_bend: float = 0.0) -> dict:
    """Generate benchmark `size` into `out` (replaced if it holds a previous benchmark); returns the manifest.

    With `real`, real meshes join (or, with real.only, make up) the compositions: see RealConfig.
    `shape_jitter` deforms the train split's instances (jitter_shape); `flat_bend` thickens and bows its
    flat procedural ones (bend_flat).
    """
    if size not in SIZES:
        raise ValueError(f"unknown size {size!r}; choose one of {sorted(SIZES)}")
    cfg = SIZES[size]
    if compositions is not None:
        if compositions < 1:
            raise ValueError("compositions must be >= 1")
        cfg = SizeConfig(**{**asdict(cfg), "compositions": compositions})
    if not 0.0 <= shape_jitter < 0.5:
        raise ValueError(f"shape jitter must be in [0, 0.5), got {shape_jitter}")
    if not 0.0 <= flat_bend <= 0.3:
        raise ValueError(f"flat bend must be in [0, 0.3], got {flat_bend}")
    if shape_jitter or flat_bend:
        cfg = SizeConfig(**{**asdict(cfg), "shape_jitter": shape_jitter, "flat_bend": flat_bend})
    final = Path(out)
    _check_output(final)
    library = real_library(real) if real is not None else None  # fails early on a wrong folder
    # Write next to the target and swap at the end, so readers never see a half-written benchmark.
    out = final.with_name(f".{final.name}.partial")
    if out.exists():
        shutil.rmtree(out)
    (out / "shards").mkdir(parents=True)
    workers = workers if workers is not None else min(2, os.cpu_count() or 1)
    t0 = time.perf_counter()
    real_only = real is not None and real.only
    fractions = REAL_ONLY_FRACTIONS if real_only else SPLIT_FRACTIONS
    plans = make_plans(cfg.compositions, seed, real_pairs(library) if real_only else None, fractions)
    leak = NameLeakFilter()
    compositions_out: list[dict] = []
    queries_out: list[dict] = []
    rejected = 0
    shard: dict[str, np.ndarray] = {}
    shard_names: list[str] = []

    def flush():
        if shard:
            name = f"shards/shard_{len(shard_names):05d}.npz"
            np.savez_compressed(out / name, **shard)
            shard_names.append(name)
            shard.clear()

    jobs = [(p, cfg, real) for p in plans]
    if workers > 1:
        pool = mp.get_context("fork").Pool(workers)
        results = pool.imap(_worker, jobs, chunksize=4)
    else:
        pool = None
        results = map(_worker, jobs)
    try:
        for arrays, record, qs, rej in tqdm(results, total=len(jobs), desc=f"generate {size}",
                                            disable=not progress, unit="comp"):
            rejected += rej
            record["shard"] = f"shards/shard_{len(shard_names):05d}.npz"
            for k, v in arrays.items():
                shard[f"{record['id']}/{k}"] = v
            for q in qs:
                leak.check(q["text"])  # the sampler already filters; this guards the written file
                q["id"] = f"q{len(queries_out):07d}"
                queries_out.append(q)
            compositions_out.append(record)
            if len(compositions_out) % cfg.shard_size == 0:
                flush()
        flush()
    finally:
        if pool is not None:
            pool.close()
            pool.join()

    key_order = ["id", "composition", "split", "text", "affordance", "target_instance", "kind"]
    with open(out / "compositions.jsonl", "w") as f:
        for c in compositions_out:
            f.write(json.dumps(c) + "\n")
    with open(out / "queries.jsonl", "w") as f:
        for q in queries_out:
            ordered = {k: q[k] for k in key_order} | {k: v for k, v in q.items() if k not in key_order}
            f.write(json.dumps(ordered) + "\n")
    with open(out / "categories.json", "w") as f:
        json.dump(categories_document(), f, indent=1)
    neg = sum(q["kind"] == "negative" for q in queries_out)
    manifest = {
        "format_version": FORMAT_VERSION,
        "name": "compass-procedural" if real is None else ("compass-real" if real_only else "compass-mixed"),
        "size": size,
        "seed": seed,
        "settings": asdict(cfg) | {
            "points_dtype": "float16", "gt_dtype": "float16",
            "soft_gt": {"sigma_rel": SIGMA_REL, "sigma_min": SIGMA_MIN, "sigma_max": SIGMA_MAX, "band": BAND},
            "min_points_per_part": MIN_POINTS_PER_PART,
            "partial_view": {"width": IMAGE_WIDTH, "height": IMAGE_HEIGHT, "fov_deg": FOV_DEG},
            "split_fractions": dict(zip(SPLITS, fractions, strict=True)),
            "real": None if real is None else asdict(real) | {
                "objects": sorted({i["source"][5:] for c in compositions_out for i in c["instances"]
                                   if i["source"].startswith("real:")}),
            },
        },
        "counts": {
            "compositions": len(compositions_out), "queries": len(queries_out), "negatives": neg,
            "pairs": len({c["pair"] for c in compositions_out}),
            "categories": len({i["category"] for c in compositions_out for i in c["instances"]}),
            "affordances": len({q["affordance"] for q in queries_out if q["kind"] == "positive"}),
            "leak_rejections": rejected,
        },
        "splits": split_stats(compositions_out, queries_out),
        "shards": shard_names,
        "generation_seconds": round(time.perf_counter() - t0, 2),
        "workers": workers,
    }
    with open(out / "manifest.json", "w") as f:
        json.dump(manifest, f, indent=1)
    publish(out, final)
    return manifest
