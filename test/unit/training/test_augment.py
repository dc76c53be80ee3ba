import numpy as np
import pytest
from compass_perception.model.configuration_compassnet import TrainConfig
from compass_perception.training.multiquery import CompositionQueries, stretch_instances


def _two_objects():
    rng = np.random.default_rng(1)
    points = (rng.normal(size=(600, 3)) * [0.05, 0.02, 0.01]).astype(np.float32)
    instance = np.repeat([0, 1], 300)
    points[300:] += [0.3, 0.0, 0.0]
    return points, instance


def test_stretch_keeps_each_centroid_and_bounds_the_stretch():
    points, instance = _two_objects()
    out = stretch_instances(points, instance, np.random.default_rng(0), 0.2, 0.0)
    assert out.dtype == points.dtype and out.shape == points.shape
    for k in (0, 1):
        a, b = points[instance == k], out[instance == k]
        np.testing.assert_allclose(b.mean(axis=0), a.mean(axis=0), atol=1e-6)
        ratio = np.linalg.norm(b - b.mean(axis=0), axis=1) / np.linalg.norm(a - a.mean(axis=0), axis=1)
        assert ratio.min() >= 0.8 - 1e-5 and ratio.max() <= 1.2 + 1e-5
        assert not np.allclose(a, b)  # the shape did change
    # each object gets a stretch of its own: the two differ
    s0 = np.linalg.lstsq(points[:300] - points[:300].mean(0), out[:300] - out[:300].mean(0), rcond=None)[0]
    s1 = np.linalg.lstsq(points[300:] - points[300:].mean(0), out[300:] - out[300:].mean(0), rcond=None)[0]
    assert not np.allclose(s0, s1, atol=1e-3)


def test_stretch_is_seeded_and_zero_leaves_points_alone():
    points, instance = _two_objects()
    a = stretch_instances(points, instance, np.random.default_rng(3), 0.15, 0.001)
    b = stretch_instances(points, instance, np.random.default_rng(3), 0.15, 0.001)
    np.testing.assert_array_equal(a, b)
    np.testing.assert_allclose(stretch_instances(points, instance, np.random.default_rng(3), 0.0, 0.0), points,
                               atol=1e-6)
    jittered = stretch_instances(points, instance, np.random.default_rng(3), 0.0, 0.002)
    assert 0.0015 < float(np.std(jittered - points)) < 0.0025


def test_composition_queries_augment_only_when_asked(tiny_bench):
    plain = CompositionQueries(tiny_bench, "train", 64, 4, seed=0)
    again = CompositionQueries(tiny_bench, "train", 64, 4, seed=0)
    stretched = CompositionQueries(tiny_bench, "train", 64, 4, seed=0, augment_scale=0.2, augment_jitter=0.001)
    np.testing.assert_array_equal(plain[0]["points"], again[0]["points"])
    assert not np.allclose(plain[0]["points"], stretched[0]["points"])
    np.testing.assert_array_equal(plain[0]["instance"], stretched[0]["instance"])
    np.testing.assert_array_equal(plain[0]["affordance"], stretched[0]["affordance"])


def test_augment_settings_are_validated():
    assert TrainConfig(augment_scale=0.15, augment_jitter=0.001, queries_per_composition=6).augment_scale == 0.15
    with pytest.raises(ValueError, match="need train.queries_per_composition"):
        TrainConfig(augment_scale=0.15)  # single-query training draws through CompassDataset, unaugmented
    with pytest.raises(ValueError, match="augment_scale"):
        TrainConfig(augment_scale=1.0)
    with pytest.raises(ValueError, match="augment_jitter"):
        TrainConfig(augment_jitter=-0.001)
