"""Instance-segmentation metrics of one frame against a ground-truth instance image (pure numpy).

Used by benchmarks/bench_segmentation.py and the clutter tests. Definitions:
- an object is *visible* when it has at least `min_pixels` pixels in the ground truth;
- predicted masks and visible objects are matched one-to-one by IoU (Hungarian), a match needs IoU >= 0.5;
  an object is *found* when it is matched;
- a mask *covers* an object when it holds at least `cover` of the object's pixels and the object makes
  up at least `cover` of the mask; a *merge* is a mask covering two or more objects, a *split* an object
  covered by two or more masks.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import linear_sum_assignment

MATCH_IOU = 0.5


@dataclass
class FrameScore:
    """Matching of one frame: per visible object its IoU with its matched mask (0 when unmatched)."""

    objects: int
    masks: int
    ious: list[float] = field(default_factory=list)
    merges: int = 0
    splits: int = 0
    spurious: int = 0

    @property
    def found(self) -> int:
        """Visible objects matched with IoU >= MATCH_IOU."""
        return sum(i >= MATCH_IOU for i in self.ious)

    @property
    def clean(self) -> bool:
        """No merge and no split in this frame."""
        return self.merges == 0 and self.splits == 0


def score_frame(masks: list[np.ndarray], truth: np.ndarray, min_pixels: int = 300, cover: float = 0.2) -> FrameScore:
    """Score boolean masks (H, W) against `truth` (H, W) int (object ids >= 0; anything else is not an object)."""
    ids, counts = np.unique(truth[truth >= 0], return_counts=True)
    visible = ids[counts >= min_pixels]
    # (masks, objects) pixel overlaps through one label image per mask
    lut = np.full(int(truth.max(initial=0)) + 2, -1, np.int64)
    lut[visible] = np.arange(len(visible))
    col = lut[np.where(truth >= 0, truth, -1)]
    inter = np.zeros((len(masks), len(visible)), np.int64)
    mask_px = np.zeros(len(masks), np.int64)
    for i, m in enumerate(masks):
        c = col[m]
        mask_px[i] = c.size
        inter[i] = np.bincount(c[c >= 0], minlength=len(visible))[: len(visible)]
    obj_px = counts[counts >= min_pixels]
    union = mask_px[:, None] + obj_px[None, :] - inter
    iou = np.where(union > 0, inter / np.maximum(union, 1), 0.0)
    score = FrameScore(objects=len(visible), masks=len(masks), ious=[0.0] * len(visible))
    if len(masks) and len(visible):
        rows, cols = linear_sum_assignment(-iou)
        for r, c in zip(rows, cols, strict=True):
            if iou[r, c] >= MATCH_IOU:
                score.ious[c] = float(iou[r, c])
        covers = (inter >= cover * obj_px[None, :]) & (inter >= cover * np.maximum(mask_px[:, None], 1))
        score.merges = int((covers.sum(axis=1) >= 2).sum())
        score.splits = int((covers.sum(axis=0) >= 2).sum())
        score.spurious = int((~covers.any(axis=1)).sum())
    else:
        score.spurious = len(masks)
    return score


def summarise(scores: list[FrameScore]) -> dict[str, float | int]:
    """Totals over frames: mean IoU of matched objects, share found, share of frames without merge/split."""
    ious = [i for s in scores for i in s.ious if i >= MATCH_IOU]
    objects = sum(s.objects for s in scores)
    return {
        "frames": len(scores),
        "objects": objects,
        "objects_found": sum(s.found for s in scores),
        "found_share": sum(s.found for s in scores) / max(objects, 1),
        "mean_iou_matched": float(np.mean(ious)) if ious else 0.0,
        "mean_iou_all": float(np.sum(ious) / max(objects, 1)),
        "frames_with_merge": sum(s.merges > 0 for s in scores),
        "frames_with_split": sum(s.splits > 0 for s in scores),
        "clean_frame_share": sum(s.clean for s in scores) / max(len(scores), 1),
        "spurious_masks": sum(s.spurious for s in scores),
    }
