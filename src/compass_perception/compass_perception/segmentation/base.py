"""The one interface every segmentation backend implements, and the mask record it returns."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np
from compass_common.camera import Intrinsics


@dataclass
class SegmentMask:
    """One instance found in a frame: a boolean mask (H, W), its label and confidence in [0, 1]."""

    mask: np.ndarray
    label: str
    score: float


@runtime_checkable
class Segmenter(Protocol):
    """A segmentation backend: RGB (+ metric depth) in, one mask per object instance out."""

    name: str

    def segment(
        self, rgb: np.ndarray, depth_m: np.ndarray | None, intrinsics: Intrinsics
    ) -> list[SegmentMask]:
        """Masks of the objects in rgb (H, W, 3) uint8 given depth_m (H, W) float32 metres (NaN invalid)."""
        ...


def mask_bbox(mask: np.ndarray) -> tuple[int, int, int, int]:
    """Pixel box (u0, v0, u1, v1) of a non-empty mask (H, W); u1 and v1 are exclusive."""
    rows = np.flatnonzero(mask.any(axis=1))
    cols = np.flatnonzero(mask.any(axis=0))
    if rows.size == 0:
        raise ValueError("mask is empty; it has no bounding box")
    return int(cols[0]), int(rows[0]), int(cols[-1]) + 1, int(rows[-1]) + 1


def mask_owners(masks: list[SegmentMask], truth: np.ndarray, share: float = 0.1) -> list[set[int]]:
    """For each mask, the ground-truth instance ids (truth >= 0) holding more than `share` of its object pixels.

    An empty set is a mask on no object (table, background); two or more, a mask merging objects.
    """
    out = []
    for m in masks:
        ids, counts = np.unique(truth[m.mask], return_counts=True)
        keep = ids >= 0
        out.append({int(i) for i, c in zip(ids[keep], counts[keep], strict=True) if c > share * counts[keep].sum()})
    return out
