"""Metrics against hand-computed cases and sklearn."""

import numpy as np
import pytest
from sklearn.metrics import roc_auc_score

from compass_perception import metrics as M


def test_auc_hand_computed():
    """Two positives, two negatives, one mis-ordered pair -> 3/4."""
    gt = np.array([1.0, 1.0, 0.0, 0.0])
    pred = np.array([0.9, 0.3, 0.5, 0.1])
    assert M.auc(pred, gt) == pytest.approx(0.75)


def test_auc_ties_count_half():
    """A positive tied with a negative counts 1/2, as in sklearn."""
    assert M.auc(np.array([0.5, 0.5]), np.array([1.0, 0.0])) == pytest.approx(0.5)


def test_auc_matches_sklearn_random():
    """Agreement with sklearn.roc_auc_score on random soft GT (threshold 0.5), with ties."""
    rng = np.random.default_rng(0)
    for _ in range(50):
        n = int(rng.integers(5, 300))
        gt = rng.random(n)
        pred = np.round(rng.random(n), 1)
        t = gt >= 0.5
        if t.all() or not t.any():
            continue
        assert M.auc(pred, gt) == pytest.approx(roc_auc_score(t, pred), abs=1e-12)


def test_empty_and_all_ones_gt():
    """Empty t -> AUC and aIoU NaN; all-ones t -> AUC NaN (one class) but aIoU defined."""
    pred = np.array([0.2, 0.8, 0.4])
    zeros = np.zeros(3)
    assert np.isnan(M.auc(pred, zeros)) and np.isnan(M.aiou(pred, zeros))
    ones = np.ones(3)
    assert np.isnan(M.auc(pred, ones))
    # thresholds linspace(0,1,20): IoU = fraction of points with pred >= thr
    thr = np.linspace(0, 1, 20)
    expected = np.mean([(pred >= t).mean() for t in thr])
    assert M.aiou(pred, ones) == pytest.approx(expected)


def test_aiou_hand_computed():
    """Perfect binary prediction -> IoU 1 at every threshold except thr=0 where all points are on."""
    gt = np.array([1.0, 1.0, 0.0, 0.0])
    pred = np.array([1.0, 1.0, 0.0, 0.0])
    # thr = 0: p_mask all ones -> IoU 2/4; thr in (0, 1]: IoU 1 (pred 1.0 >= 1.0 holds)
    assert M.aiou(pred, gt) == pytest.approx((0.5 + 19 * 1.0) / 20)


def test_sim_and_mae_hand_computed():
    """SIM of identical maps is 1, of disjoint maps 0; MAE is the mean abs difference."""
    g = np.array([0.0, 1.0, 1.0, 0.0])
    assert M.sim(g, g) == pytest.approx(1.0)
    assert M.sim(np.array([1.0, 0, 0, 1.0]), g) == pytest.approx(0.0)
    assert M.sim(np.array([0.0, 1.0, 0.0, 0.0]), g) == pytest.approx(0.5)
    assert M.mae(np.array([0.5, 0.5, 1.0, 0.0]), g) == pytest.approx(0.25)
    assert M.sim(np.zeros(4), np.zeros(4)) == 0.0


def test_bad_input_raises():
    with pytest.raises(ValueError, match="differ in length"):
        M.auc(np.zeros(3), np.zeros(4))
    with pytest.raises(ValueError, match="finite"):
        M.mae(np.array([np.nan]), np.array([0.0]))
    with pytest.raises(ValueError, match="empty"):
        M.sim(np.zeros(0), np.zeros(0))


def test_predicted_target_and_instance_scores():
    pred = np.array([0.1, 0.9, 0.2, 0.3, 0.0])
    inst = np.array([0, 1, 1, 2, -1])
    ids, scores = M.instance_scores(pred, inst)
    assert ids.tolist() == [0, 1, 2] and scores.tolist() == [0.1, 0.9, 0.3]
    assert M.predicted_target(pred, inst) == 1
    assert M.predicted_target(pred * 0.1, inst, threshold=0.5) == -1


def test_accumulator_summary_and_breakdown():
    """Nanmean skips a NaN AUC; negatives give abstention accuracy and false activation apart."""
    acc = M.MetricAccumulator()
    acc.add(np.array([0.9, 0.1]), np.array([1.0, 0.0]), negative=False, target_instance=0,
            pred_target_instance=0, affordance="cut", pair="p1")
    acc.add(np.array([0.5, 0.5]), np.array([1.0, 1.0]), negative=False, target_instance=1,
            pred_target_instance=0, affordance="cut", pair="p2")
    acc.add(np.array([0.2, 0.4]), np.zeros(2), negative=True, pred_target_instance=-1, affordance="ride")
    acc.add(np.array([0.6, 0.8]), np.zeros(2), negative=True, pred_target_instance=1, affordance="ride")
    s = acc.summary()
    assert s["n_positive"] == 2 and s["n_negative"] == 2
    assert s["auc"] == pytest.approx(1.0)  # second sample has one class -> NaN, skipped
    assert s["target_instance_accuracy"] == pytest.approx(0.5)
    assert s["abstention_accuracy"] == pytest.approx(0.5)
    assert s["false_activation"] == pytest.approx((0.3 + 0.7) / 2)
    br = acc.breakdown("pair")
    assert set(br) == {"p1", "p2"} and br["p1"]["target_instance_accuracy"] == 1.0
    assert acc.breakdown("affordance")["ride"]["n_negative"] == 2
    assert s["choice_accuracy"] != s["choice_accuracy"]  # NaN: no sample gave its best instance


def test_choice_accuracy_ignores_the_abstention_threshold():
    """An abstained positive is wrong for target accuracy but right for choice when its top instance fits."""
    acc = M.MetricAccumulator()
    acc.add(np.array([0.3, 0.1]), np.array([1.0, 0.0]), negative=False, target_instance=0,
            pred_target_instance=-1, best_instance=0)
    acc.add(np.array([0.9, 0.1]), np.array([1.0, 0.0]), negative=False, target_instance=1,
            pred_target_instance=0, best_instance=0)
    s = acc.summary()
    assert s["target_instance_accuracy"] == 0.0 and s["choice_accuracy"] == pytest.approx(0.5)
