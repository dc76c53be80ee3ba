"""compass_common.plane_fit: a seeded RANSAC plane that is the same on every call."""

import numpy as np
import pytest
from compass_common.plane_fit import ransac_plane


def _table(seed=0, n=6000, outliers=0.3):
    rng = np.random.default_rng(seed)
    normal = np.array([0.1, -0.2, 1.0]) / np.linalg.norm([0.1, -0.2, 1.0])
    u = np.cross(normal, [1.0, 0, 0])
    u /= np.linalg.norm(u)
    v = np.cross(normal, u)
    k = int(n * (1 - outliers))
    ab = rng.uniform(-0.5, 0.5, (k, 2))
    plane_pts = ab[:, :1] * u + ab[:, 1:] * v + rng.normal(0, 0.002, (k, 1)) * normal + normal * 0.7
    clutter = rng.uniform(-0.3, 0.3, (n - k, 3)) + normal * 0.85
    return np.concatenate([plane_pts, clutter]), normal, -0.7


def test_recovers_the_plane_under_clutter():
    """30% clutter above a noisy plane: normal within 0.5 degree, offset within 1 mm, inliers are the plane."""
    pts, normal, offset = _table()
    plane, inliers = ransac_plane(pts, 0.01, 200, seed=0)
    sign = np.sign(plane[:3] @ normal)
    assert np.degrees(np.arccos(min(1.0, sign * plane[:3] @ normal))) < 0.5
    assert abs(sign * plane[3] - offset) < 1e-3
    assert inliers[:4200].mean() > 0.99 and inliers[4200:].mean() < 0.05


def test_same_points_same_seed_same_plane_every_call():
    """Repeated calls agree bit for bit (open3d's threaded segment_plane does not); the subset path too."""
    pts, _, _ = _table(1)
    first = ransac_plane(pts, 0.01, 100, seed=3, max_score_points=1000)
    for _ in range(5):
        again = ransac_plane(pts, 0.01, 100, seed=3, max_score_points=1000)
        assert np.array_equal(first[0], again[0]) and np.array_equal(first[1], again[1])


@pytest.mark.parametrize("points, match", [
    (np.zeros((2, 3)), "N >= 3"),
    (np.array([[0, 0, 0], [1, 0, 0], [np.nan, 0, 0]]), "finite"),
    (np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0], [3, 0, 0]], float), "collinear"),
])
def test_bad_input_is_refused(points, match):
    """Too few, non-finite or collinear points raise ValueError saying which."""
    with pytest.raises(ValueError, match=match):
        ransac_plane(points, 0.01, 50)
