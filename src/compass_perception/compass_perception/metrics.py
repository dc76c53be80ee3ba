"""Affordance-grounding metrics as in the LASO/IAGNet evaluation code, plus negatives and instance accuracy.

Per positive sample (pred, gt of shape (N,), values in [0,1]), t = gt >= 0.5:
  AUC  = ROC-AUC(t, pred) (ties get average ranks, as sklearn's roc_auc_score); NaN when t has one class
  aIoU = mean over thresholds linspace(0, 1, 20) of |(pred >= thr) & t| / |(pred >= thr) | t|; NaN for empty t
  SIM  = sum(min(pred / sum(pred), gt / sum(gt))) (an eps keeps all-zero maps at 0)
  MAE  = mean |pred - gt|
Dataset figures average samples with nanmean. The paper reports aIoU and AUC in percent (x100).
Negative queries (gt all zero) are reported apart: abstention accuracy (predicted target -1) and false
activation (mean predicted affordance). Target-instance accuracy: the predicted target instance equals
the true one (positives).
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Iterable

import numpy as np
from scipy.stats import rankdata

IOU_THRESHOLDS = np.linspace(0.0, 1.0, 20)
GT_THRESHOLD = 0.5
SIM_EPS = 1e-12


def _check(pred: np.ndarray, gt: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    pred = np.asarray(pred, dtype=np.float64).reshape(-1)
    gt = np.asarray(gt, dtype=np.float64).reshape(-1)
    if pred.shape != gt.shape:
        raise ValueError(f"pred and gt differ in length: {pred.shape[0]} vs {gt.shape[0]}")
    if pred.size == 0:
        raise ValueError("empty prediction")
    if not (np.isfinite(pred).all() and np.isfinite(gt).all()):
        raise ValueError("pred and gt must be finite (no NaN/inf)")
    return pred, gt


def auc(pred: np.ndarray, gt: np.ndarray) -> float:
    """ROC-AUC of pred (N,) against t = gt >= 0.5; NaN when t is all false or all true."""
    pred, gt = _check(pred, gt)
    t = gt >= GT_THRESHOLD
    n_pos = int(t.sum())
    n_neg = t.size - n_pos
    if n_pos == 0 or n_neg == 0:
        return float("nan")
    ranks = rankdata(pred)  # average ranks for ties (Mann-Whitney U form of the AUC)
    return float((ranks[t].sum() - n_pos * (n_pos + 1) / 2) / (n_pos * n_neg))


def aiou(pred: np.ndarray, gt: np.ndarray) -> float:
    """Mean IoU of (pred >= thr) with t = gt >= 0.5 over linspace(0, 1, 20); NaN for an empty t."""
    pred, gt = _check(pred, gt)
    t = gt >= GT_THRESHOLD
    if not t.any():
        return float("nan")
    p = pred[None, :] >= IOU_THRESHOLDS[:, None]
    inter = (p & t[None]).sum(axis=1)
    union = (p | t[None]).sum(axis=1)
    return float(np.mean(inter / union))


def sim(pred: np.ndarray, gt: np.ndarray) -> float:
    """Histogram intersection of the normalised maps: sum(min(p / sum p, g / sum g))."""
    pred, gt = _check(pred, gt)
    return float(np.minimum(pred / (pred.sum() + SIM_EPS), gt / (gt.sum() + SIM_EPS)).sum())


def mae(pred: np.ndarray, gt: np.ndarray) -> float:
    """Mean absolute error."""
    pred, gt = _check(pred, gt)
    return float(np.abs(pred - gt).mean())


def sample_metrics(pred: np.ndarray, gt: np.ndarray) -> dict[str, float]:
    """AUC, aIoU, SIM and MAE of one sample."""
    return {"auc": auc(pred, gt), "aiou": aiou(pred, gt), "sim": sim(pred, gt), "mae": mae(pred, gt)}


def false_activation(pred: np.ndarray) -> float:
    """Mean predicted affordance of a negative sample (its GT is all zero)."""
    p = np.asarray(pred, dtype=np.float64)
    if p.size == 0:
        raise ValueError("empty prediction")
    return float(p.mean())


def instance_scores(pred: np.ndarray, instance: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(ids (K,), max predicted affordance per instance (K,)) over points with instance >= 0."""
    pred = np.asarray(pred, dtype=np.float64).reshape(-1)
    instance = np.asarray(instance).reshape(-1)
    if pred.shape != instance.shape:
        raise ValueError("pred and instance differ in length")
    valid = instance >= 0
    ids = np.unique(instance[valid])
    scores = np.array([pred[valid & (instance == k)].max() for k in ids]) if ids.size else np.zeros(0)
    return ids, scores


def predicted_target(pred: np.ndarray, instance: np.ndarray, threshold: float = 0.5) -> int:
    """The instance with the highest score, or -1 (abstain) when no score reaches `threshold`."""
    ids, scores = instance_scores(pred, instance)
    if ids.size == 0 or scores.max() < threshold:
        return -1
    return int(ids[np.argmax(scores)])


class MetricAccumulator:
    """Collects per-sample records and summarises them overall or per group (affordance, pair, ...)."""

    def __init__(self):
        self.records: list[dict] = []

    def add(self, pred: np.ndarray, gt: np.ndarray, *, negative: bool, target_instance: int = -1,
            pred_target_instance: int | None = None, best_instance: int | None = None, **groups) -> dict:
        """Add one sample; `groups` are labels to break down by (e.g. affordance="cut", pair="...").

        pred_target_instance is the decision (-1 = abstain); best_instance the top-scoring instance
        whatever the abstention threshold (for choice accuracy).
        """
        pred, gt = _check(pred, gt)
        rec: dict = {"negative": bool(negative), **groups}
        if negative:
            rec["false_activation"] = false_activation(pred)
            rec["max_activation"] = float(pred.max())
            if pred_target_instance is not None:
                rec["abstained"] = pred_target_instance == -1
        else:
            rec.update(sample_metrics(pred, gt))
            if pred_target_instance is not None:
                rec["target_correct"] = pred_target_instance == target_instance
            if best_instance is not None:
                rec["choice_correct"] = best_instance == target_instance
        self.records.append(rec)
        return rec

    def summary(self) -> dict:
        """Overall figures (see summarize)."""
        return summarize(self.records)

    def breakdown(self, key: str) -> dict[str, dict]:
        """Figures per value of group label `key` (see breakdown)."""
        return breakdown(self.records, key)


def _nanmean(values: list[float]) -> float:
    a = np.asarray(values, dtype=np.float64)
    if a.size == 0 or np.isnan(a).all():
        return float("nan")
    return float(np.nanmean(a))


def summarize(records: Iterable[dict]) -> dict:
    """Overall figures of per-sample records.

    nanmean of auc/aiou/sim/mae over positives; abstention accuracy and false activation over negatives;
    target-instance accuracy over positives that carry a predicted target (abstaining counts as wrong);
    choice accuracy over positives that carry a best instance (the top-scoring instance is the target,
    whether or not the model abstained: which object, apart from whether any).
    """
    records = list(records)
    pos = [r for r in records if not r["negative"]]
    neg = [r for r in records if r["negative"]]
    out: dict = {"n_positive": len(pos), "n_negative": len(neg)}
    for k in ("auc", "aiou", "sim", "mae"):
        out[k] = _nanmean([r[k] for r in pos])
    tc = [r["target_correct"] for r in pos if "target_correct" in r]
    out["target_instance_accuracy"] = float(np.mean(tc)) if tc else float("nan")
    cc = [r["choice_correct"] for r in pos if "choice_correct" in r]
    out["choice_accuracy"] = float(np.mean(cc)) if cc else float("nan")
    ab = [r["abstained"] for r in neg if "abstained" in r]
    out["abstention_accuracy"] = float(np.mean(ab)) if ab else float("nan")
    out["false_activation"] = _nanmean([r["false_activation"] for r in neg])
    return out


def breakdown(records: Iterable[dict], key: str) -> dict[str, dict]:
    """summarize() per value of `key` (records without that key are skipped)."""
    groups: dict[str, list[dict]] = defaultdict(list)
    for r in records:
        if key in r:
            groups[str(r[key])].append(r)
    return {g: summarize(rs) for g, rs in sorted(groups.items())}
