"""merging.py (region-pair features, the learned merge model, union of pairs) and compass-train-merge."""

from __future__ import annotations

import json

import numpy as np
import pytest
from compass_perception.segmentation.geometric import GeometricSegmenter
from compass_perception.segmentation.merging import (
    DEFAULT_MODEL,
    FEATURES,
    EdgeGeometry,
    MergeModel,
    merge_regions,
    pair_features,
)
from compass_perception.segmentation.regions import neighbour_pairs
from compass_perception.segmentation.train_merge import main as train_merge
from compass_perception.segmentation.train_merge import region_majority


def test_merge_regions_joins_pairs_above_the_threshold_and_their_chains():
    """0-1 and 1-2 above the threshold join all three (smallest label); 3-4 below it stay; -1 stays -1."""
    labels = np.array([0, 0, 1, 2, 3, 4, -1, 4])
    pairs = np.array([[0, 1], [1, 2], [3, 4]])
    out = merge_regions(labels, pairs, np.array([0.9, 0.8, 0.6]), threshold=0.7)
    assert out.tolist() == [0, 0, 0, 0, 3, 4, -1, 4]
    assert merge_regions(labels, pairs, np.array([0.9, 0.8, 0.6]), threshold=0.95).tolist() == labels.tolist()


def _two_regions(step: float):
    """A 4 x 6 grid 0.5 m away, 5 mm spacing, left half region 0 (red), right half region 1 (blue) raised by step."""
    v, u = np.mgrid[0:4, 0:6]
    points = np.stack([u * 0.005, v * 0.005, np.full(u.shape, 0.5)], -1).reshape(-1, 3).astype(np.float32)
    labels = (u >= 3).ravel().astype(np.int64)
    points[labels == 1, 2] -= step
    normals = np.tile(np.array([0.0, 0.0, -1.0], np.float32), (len(points), 1))
    lab = np.where(labels[:, None] == 0, [[50.0, 60.0, 40.0]], [[40.0, 10.0, -50.0]]).astype(np.float32)
    height = np.where(labels == 0, 0.02, 0.02 + step)
    a, b = neighbour_pairs((4, 6))
    gap = np.full(len(a), 0.008)
    near = EdgeGeometry.of(points, normals, np.ones(len(points), bool), a, b, gap).dist <= 3 * gap
    return labels, a, b, near, (points, normals, np.ones(len(points), bool), gap), lab, height


def test_pair_features_describe_the_shared_boundary_and_both_regions():
    """One adjacent pair with 4 boundary edges; closeness, colour step and heights read as built."""
    labels, a, b, near, edges, lab, height = _two_regions(step=0.0)
    pairs, features = pair_features(labels, a, b, near, *edges, lab, height)
    assert pairs.tolist() == [[0, 1]] and features.shape == (1, len(FEATURES)) and np.isfinite(features).all()
    row = dict(zip(FEATURES, features[0], strict=True))
    assert row["log boundary edges"] == pytest.approx(np.log1p(4))
    assert row["share of boundary edges close in 3D"] == 1.0 and row["share concave"] == 0.0
    assert row["hue distance of the region medians / 20"] == pytest.approx(np.hypot(50, 90) / 20, rel=1e-5)
    assert row["lower top height (m x 20)"] == pytest.approx(0.4, rel=1e-5)
    # a 2 cm step between the halves: the boundary is no longer close in 3D
    labels, a, b, near, edges, lab, height = _two_regions(step=0.02)
    _, stepped = pair_features(labels, a, b, np.ones(len(a), bool), *edges, lab, height)
    assert dict(zip(FEATURES, stepped[0], strict=True))["share of boundary edges close in 3D"] == 0.0
    # no second region: no pair, features with the right width
    pairs, features = pair_features(np.zeros(24, np.int64), a, b, near, *edges, lab, height)
    assert pairs.shape == (0, 2) and features.shape == (0, len(FEATURES))


def _model(threshold: float = 0.5, members: int = 2) -> MergeModel:
    rng = np.random.default_rng(0)
    f, h = len(FEATURES), 4
    layers = tuple(((rng.normal(size=(h, f)).astype(np.float32), rng.normal(size=h).astype(np.float32)),
                    (rng.normal(size=(1, h)).astype(np.float32), rng.normal(size=1).astype(np.float32)))
                   for _ in range(members))
    return MergeModel(rng.normal(size=f).astype(np.float32), np.ones(f, np.float32), layers, threshold)


def test_merge_model_saves_loads_and_refuses_other_features(tmp_path):
    """Same probabilities after a round trip; a model of other features or a missing folder is refused."""
    model = _model(0.7)
    model.save(tmp_path / "m", {"command": "test"})
    loaded = MergeModel.load(tmp_path / "m")
    x = np.random.default_rng(1).normal(size=(5, len(FEATURES))).astype(np.float32)
    assert loaded.threshold == 0.7
    np.testing.assert_allclose(loaded.probability(x), model.probability(x), rtol=1e-6)
    assert ((loaded.probability(x) > 0) & (loaded.probability(x) < 1)).all()
    # the probability is the members' mean
    alone = [MergeModel(model.mean, model.std, (m,), 0.7).probability(x) for m in model.members]
    np.testing.assert_allclose(model.probability(x), np.mean(alone, axis=0), rtol=1e-6)
    config = json.loads((tmp_path / "m" / "config.json").read_text())
    (tmp_path / "m" / "config.json").write_text(json.dumps({**config, "features": config["features"][:-1]}))
    with pytest.raises(ValueError, match="other features"):
        MergeModel.load(tmp_path / "m")
    with pytest.raises(FileNotFoundError, match="compass-train-merge"):
        MergeModel.load(tmp_path / "nowhere")


def test_the_shipped_model_loads_with_its_card():
    """The packaged default has weights, a threshold chosen on validation and a model card."""
    model = MergeModel.load(DEFAULT_MODEL)
    assert 0 < model.threshold < 1 and model.mean.shape == (len(FEATURES) + 1,) and model.reads_boundary
    card = json.loads((DEFAULT_MODEL / "config.json").read_text())
    assert card["threshold"] == model.threshold and card["val_first_seed"] == 0
    assert "compass-train-merge" in (DEFAULT_MODEL / "README.md").read_text()
    assert GeometricSegmenter().merge_model is not None  # the default segmenter uses it, with the boundary cue
    assert card["boundary_model"] == "default" and GeometricSegmenter().boundary_model is not None


def test_region_majority_takes_the_most_common_truth_per_region():
    """Region 0 mostly object 3, region 1 mostly table (-1), region 2 absent."""
    labels = np.array([0, 0, 0, 1, 1, 3, -1])
    truth = np.array([3, 3, 1, -1, -1, 2, 5])
    assert region_majority(labels, truth).tolist() == [3, -1, -9, 2]


def test_compass_train_merge_writes_a_loadable_model(tmp_path):
    """Two procedural training frames, one validation frame: weights, config and card are written."""
    out = tmp_path / "model"
    assert train_merge(["--out", str(out), "--frames", "2", "--val-frames", "1", "--epochs", "1",
                        "--members", "2", "--thresholds", "0.5", "0.8"]) == 0
    model = MergeModel.load(out)
    assert len(model.members) == 2
    card = json.loads((out / "config.json").read_text())
    assert model.threshold in (0.5, 0.8) and len(card["validation"]) == 2 and card["train_frames"] == 2
    assert "2 rendered clutter frames" in (out / "README.md").read_text()


def test_compass_train_merge_help_and_bad_arguments(capsys):
    """--help describes the command; a threshold outside (0, 1) is refused before any rendering."""
    with pytest.raises(SystemExit) as done:
        train_merge(["--help"])
    assert done.value.code == 0 and "region-merge model" in capsys.readouterr().out
    with pytest.raises(SystemExit) as done:
        train_merge(["--out", "x", "--thresholds", "1.5"])
    assert done.value.code == 2 and "(0, 1)" in capsys.readouterr().err
