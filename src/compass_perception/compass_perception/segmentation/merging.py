"""Learned merging of over-segmented regions: a region adjacency graph scored by a small classifier.

Region growing with one threshold per cue either merges touching objects or splits multi-coloured and
creased ones; no single setting does both on real clutter. So the geometric segmenter over-segments
first (colour edges and every sharp concave crease cut) and then decides, for every pair of adjacent
regions, whether they are one object from what their whole shared boundary and the two regions look
like: how much of the boundary is close in 3D, concave or sharply folded, the colour change across it
and between the regions' median colours, their sizes, heights and how long the boundary is relative to
them. A few two-layer perceptrons (`MergeModel`, trained from different seeds on rendered clutter
frames with ground-truth instances by `compass-train-merge`) give each pair a probability, their mean;
pairs above the threshold are joined (chains too).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from compass_perception.segmentation.regions import hue_distance, region_members, smallest_joined

#: Region-pair features, in the order `pair_features` stacks them (the model card lists them too).
FEATURES = (
    "log boundary edges", "share of boundary edges close in 3D", "share concave",
    "share concave and sharper than 25 deg",
    "mean normal angle / 90 deg", "mean hue step / 20", "mean lightness step / 20", "mean 3D gap / joining gap",
    "hue distance of the region medians / 20", "lightness distance of the region medians / 20",
    "log size of the smaller region", "log size of the larger region", "boundary edges / sqrt(smaller size)",
    "lower top height (m x 20)", "higher top height (m x 20)", "lower base height (m x 20)",
    "higher base height (m x 20)", "summed chroma of the region medians / 20",
)
#: Appended to FEATURES when the segmenter runs the boundary cue (`boundary.py`).
BOUNDARY_FEATURE = "mean boundary-model probability of one object along the boundary"
#: Where the shipped model lives (trained by compass-train-merge; see its README.md model card).
DEFAULT_MODEL = Path(__file__).resolve().parent.parent / "checkpoints" / "region_merge"


@dataclass(frozen=True)
class EdgeGeometry:
    """Per grid edge (a, b): 3D distance (E,), the joining gap (E,), LCCP convexity (E,), normal angle (E,) deg."""

    dist: np.ndarray
    gap: np.ndarray
    convexity: np.ndarray
    angle: np.ndarray
    normals_ok: np.ndarray

    @classmethod
    def of(cls, points: np.ndarray, normals: np.ndarray, normal_ok: np.ndarray, a: np.ndarray, b: np.ndarray,
           gap: np.ndarray) -> EdgeGeometry:
        """From flat points (P, 3), unit normals (P, 3) (any value where not normal_ok (P,)) and pairs (a, b)."""
        d = points[a] - points[b]
        both = normal_ok[a] & normal_ok[b]
        cos = np.clip(np.einsum("ij,ij->i", normals[a], normals[b]), -1.0, 1.0)
        return cls(dist=np.linalg.norm(d, axis=1), gap=gap,
                   convexity=np.einsum("ij,ij->i", normals[a] - normals[b], d),
                   angle=np.where(both, np.degrees(np.arccos(cos)), 0.0), normals_ok=both)


def pair_features(labels: np.ndarray, a: np.ndarray, b: np.ndarray, near: np.ndarray, points: np.ndarray,
                  normals: np.ndarray, normal_ok: np.ndarray, gap: np.ndarray, lab: np.ndarray,
                  height: np.ndarray, affinity: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Adjacent region pairs (M, 2) (smaller label first) and their features (M, len(FEATURES)) float32.

    With the boundary model's probabilities `affinity` (E,) for the pairs (a, b), their mean along each
    boundary is appended (BOUNDARY_FEATURE).

    labels (P,) region of each grid point (-1 none); (a, b) the grid's neighbour pairs (E,), `near` (E,)
    marking those within reach, gap (E,) their joining distance; points (P, 3), unit normals (P, 3)
    (any value where not normal_ok (P,)), lab (P, 3) Lab colour and height (P,) metres above the table
    of the grid points. Only the boundary edges (near, two different regions) are measured.
    """
    la, lb = labels[a], labels[b]
    on = near & (la >= 0) & (lb >= 0) & (la != lb)
    n = int(labels.max(initial=-1)) + 1
    columns = len(FEATURES) + (affinity is not None)
    if not on.any():
        return np.zeros((0, 2), np.int64), np.zeros((0, columns), np.float32)
    lo, hi = np.minimum(la[on], lb[on]), np.maximum(la[on], lb[on])
    a, b = a[on], b[on]
    edges = EdgeGeometry.of(points, normals, normal_ok, a, b, gap[on])
    keys, inv = np.unique(lo.astype(np.int64) * n + hi, return_inverse=True)
    count = np.bincount(inv).astype(np.float64)

    def boundary_mean(values: np.ndarray) -> np.ndarray:
        return np.bincount(inv, weights=values.astype(np.float64)) / count

    concave = edges.normals_ok & (edges.convexity < 0)
    hue_step = hue_distance(lab[a, 1:], lab[b, 1:])
    x, y = keys // n, keys % n
    stats = _region_stats(labels, n, np.unique(np.r_[x, y]), lab, height)
    size, med_a, med_b, med_l, top, base = stats
    smaller = np.minimum(size[x], size[y])
    features = np.stack([
        np.log1p(count), boundary_mean(edges.dist <= edges.gap), boundary_mean(concave),
        boundary_mean(concave & (edges.angle > 25.0)), boundary_mean(edges.angle) / 90,
        boundary_mean(hue_step) / 20, boundary_mean(np.abs(lab[a, 0] - lab[b, 0])) / 20,
        boundary_mean(edges.dist / edges.gap), np.hypot(med_a[x] - med_a[y], med_b[x] - med_b[y]) / 20,
        np.abs(med_l[x] - med_l[y]) / 20, np.log1p(smaller), np.log1p(np.maximum(size[x], size[y])),
        count / np.sqrt(smaller), np.minimum(top[x], top[y]) * 20, np.maximum(top[x], top[y]) * 20,
        np.minimum(base[x], base[y]) * 20, np.maximum(base[x], base[y]) * 20,
        (np.hypot(med_a[x], med_b[x]) + np.hypot(med_a[y], med_b[y])) / 20,
    ], axis=1)
    if affinity is not None:
        features = np.concatenate([features, boundary_mean(affinity[on])[:, None]], axis=1)
    return np.stack([x, y], axis=1), np.nan_to_num(features).astype(np.float32)


def _region_stats(labels: np.ndarray, n: int, ids: np.ndarray, lab: np.ndarray,
                  height: np.ndarray) -> tuple[np.ndarray, ...]:
    """Per label (n,): size, median a, b and L, top (98th percentile height), base (2nd); filled for ids only."""
    labelled = labels >= 0
    size = np.bincount(labels[labelled], minlength=n).astype(np.float64)
    med_a, med_b, med_l, top, base = (np.zeros(n) for _ in range(5))
    wanted = np.zeros(n, bool)
    wanted[ids] = True
    for k, members in zip(*region_members(labels), strict=True):
        if wanted[k]:
            med_l[k], med_a[k], med_b[k] = np.median(lab[members], axis=0)
            base[k], top[k] = np.percentile(height[members], [2, 98])
    return size, med_a, med_b, med_l, top, base


def merge_regions(labels: np.ndarray, pairs: np.ndarray, probability: np.ndarray, threshold: float) -> np.ndarray:
    """Labels (P,) with every pair (M, 2) whose probability (M,) exceeds threshold joined (chains too).

    Each joined group takes its smallest label; -1 stays -1.
    """
    keep = probability > threshold
    lut = smallest_joined(int(labels.max(initial=-1)) + 1, pairs[keep, 0], pairs[keep, 1])
    return np.where(labels >= 0, lut[np.maximum(labels, 0)], -1)


Layers = tuple[tuple[np.ndarray, np.ndarray], ...]  # (weight (out, in), bias (out,)) per layer


@dataclass(frozen=True)
class MergeModel:
    """ReLU perceptrons over standardised `FEATURES`; their mean probability that a pair is one object.

    Several members trained from different seeds vote because one is noticeably seed-dependent at
    the threshold (on the validation frames, single members ranged over 4 points of clean frames).
    """

    mean: np.ndarray
    std: np.ndarray
    members: tuple[Layers, ...]
    threshold: float

    @property
    def reads_boundary(self) -> bool:
        """Whether it was trained with the boundary cue's feature (BOUNDARY_FEATURE)."""
        return len(self.mean) == len(FEATURES) + 1

    def probability(self, features: np.ndarray) -> np.ndarray:
        """(M,) for features (M, len(FEATURES))."""
        x = (features.astype(np.float32) - self.mean) / self.std
        total = np.zeros(len(x), np.float64)
        for layers in self.members:
            h = x
            for i, (weight, bias) in enumerate(layers):
                h = h @ weight.T + bias
                if i < len(layers) - 1:
                    h = np.maximum(h, 0.0)
            total += 1.0 / (1.0 + np.exp(-h[:, 0].astype(np.float64)))
        return total / len(self.members)

    def save(self, folder: Path, card: dict) -> None:
        """weights.npz and config.json (threshold, features, and `card`: how it was trained) in folder."""
        folder.mkdir(parents=True, exist_ok=True)
        arrays = {"mean": self.mean, "std": self.std}
        for j, layers in enumerate(self.members):
            for i, (weight, bias) in enumerate(layers):
                arrays[f"member{j}_weight{i}"], arrays[f"member{j}_bias{i}"] = weight, bias
        np.savez(folder / "weights.npz", **arrays)
        (folder / "config.json").write_text(json.dumps(
            {"threshold": self.threshold, "features": self.features, **card}, indent=1) + "\n")

    @property
    def features(self) -> list[str]:
        """The names of the features it reads, in order."""
        return [*FEATURES, BOUNDARY_FEATURE][: len(self.mean)]

    @classmethod
    def load(cls, folder: str | Path) -> MergeModel:
        """From a folder written by `save`; FileNotFoundError / ValueError name what is wrong."""
        folder = Path(folder).expanduser()
        if not (folder / "weights.npz").is_file() or not (folder / "config.json").is_file():
            raise FileNotFoundError(f"region-merge model folder '{folder}' needs weights.npz and config.json "
                                    "(written by compass-train-merge)")
        config = json.loads((folder / "config.json").read_text())
        if list(config.get("features", [])) not in (list(FEATURES), [*FEATURES, BOUNDARY_FEATURE]):
            raise ValueError(f"region-merge model '{folder}' was trained on other features than this version "
                             "computes; retrain it with compass-train-merge")
        with np.load(folder / "weights.npz", allow_pickle=False) as data:
            count = len({key.split("_")[0] for key in data.files if key.startswith("member")})
            if count == 0:
                raise ValueError(f"region-merge model '{folder}' holds no member weights (an older layout?); "
                                 "retrain it with compass-train-merge")
            members = []
            for j in range(count):
                depth = sum(1 for key in data.files if key.startswith(f"member{j}_weight"))
                members.append(tuple((data[f"member{j}_weight{i}"].astype(np.float32),
                                      data[f"member{j}_bias{i}"].astype(np.float32)) for i in range(depth)))
            return cls(data["mean"].astype(np.float32), data["std"].astype(np.float32), tuple(members),
                       float(config["threshold"]))
