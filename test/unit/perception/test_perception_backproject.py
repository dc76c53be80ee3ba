"""Back-projection and outlier filtering: the pixel-centre convention and the subset contract."""

from __future__ import annotations

import numpy as np
import open3d as o3d
import pytest
from compass_common.camera import Intrinsics
from compass_perception.backproject import (
    OutlierFilter,
    backproject_image,
    backproject_pixels,
    mask_to_cloud,
    voxel_downsample,
)
from unit.perception.perception_synthetic import look_at


def _raycast_sphere(width=160, height=120, fx=140.0, fy=150.0, cx=83.0, cy=57.0):
    """Depth and true camera-frame hit points of a sphere, rays through pixel centres (u+0.5, v+0.5)."""
    scene = o3d.t.geometry.RaycastingScene()
    sphere = o3d.geometry.TriangleMesh.create_sphere(0.3, resolution=60).translate((0.05, -0.03, 1.0))
    scene.add_triangles(o3d.t.geometry.TriangleMesh.from_legacy(sphere))
    k = np.array([[fx, 0, cx], [0, fy, cy], [0, 0, 1]])
    rays = scene.create_rays_pinhole(o3d.core.Tensor(k), o3d.core.Tensor(np.eye(4)), width, height)
    t_hit = scene.cast_rays(rays)["t_hit"].numpy()
    r = rays.numpy()
    hits = r[..., :3] + t_hit[..., None] * r[..., 3:]
    depth = np.where(np.isfinite(t_hit), hits[..., 2], np.nan).astype(np.float32)
    return depth, hits, (fx, fy, cx, cy, width, height)


def test_backprojection_matches_raycast_to_sub_millimetre():
    """Pixel (u, v) back-projects onto the ray through (u+0.5, v+0.5) when cx, cy are shifted by -0.5."""
    depth, hits, (fx, fy, cx, cy, w, h) = _raycast_sphere()
    intr = Intrinsics(fx, fy, cx - 0.5, cy - 0.5, w, h)
    grid = backproject_image(depth, intr)
    ok = np.isfinite(depth)
    assert ok.sum() > 2000
    err = np.linalg.norm(grid[ok] - hits[ok], axis=1)
    assert err.max() < 1e-4
    # Without the half-pixel shift the error is millimetres: the test can tell the conventions apart.
    unshifted = backproject_image(depth, Intrinsics(fx, fy, cx, cy, w, h))
    assert np.linalg.norm(unshifted[ok] - hits[ok], axis=1).mean() > 1e-3


def test_backproject_pixels_agrees_with_image_and_strides():
    """Pixel-list and organised back-projection agree, including strided grids."""
    depth, _, (fx, fy, cx, cy, w, h) = _raycast_sphere()
    intr = Intrinsics(fx, fy, cx, cy, w, h)
    v, u = np.nonzero(np.isfinite(depth))
    np.testing.assert_allclose(backproject_pixels(depth, intr, v, u), backproject_image(depth, intr)[v, u],
                               atol=1e-6)
    strided = backproject_image(depth, intr, stride=3)
    np.testing.assert_allclose(strided[10, 20], backproject_image(depth, intr)[30, 60], atol=1e-6, equal_nan=True)


def test_mask_to_cloud_drops_invalid_depth_and_keeps_colours():
    """Only mask pixels with finite positive depth become points; each keeps its own pixel's colour."""
    depth = np.full((4, 5), 2.0, np.float32)
    depth[0, 0], depth[1, 1], depth[2, 2] = np.nan, 0.0, -1.0
    rgb = np.arange(4 * 5 * 3, dtype=np.uint8).reshape(4, 5, 3)
    mask = np.zeros((4, 5), bool)
    mask[:3, :3] = True
    points, colors, n_valid = mask_to_cloud(mask, depth, rgb, Intrinsics(1.0, 1.0, 2.0, 1.5, 5, 4))
    assert n_valid == 6
    assert points.shape == (6, 3) and colors.shape == (6, 3) and points.dtype == np.float32
    assert np.all(points[:, 2] == 2.0)
    np.testing.assert_array_equal(colors[0], rgb[0, 1])  # (0, 0) was NaN: first point is (u=1, v=0)
    np.testing.assert_allclose(points[0], [(1 - 2.0) * 2.0, (0 - 1.5) * 2.0, 2.0])


@pytest.mark.parametrize("method", ["statistical", "radius"])
def test_outlier_filter_removes_a_flying_pixel(method):
    """A point far from a dense patch is removed; the patch stays."""
    rng = np.random.default_rng(0)
    patch = rng.normal(0, 0.005, (500, 3)) + [0, 0, 1.0]
    points = np.vstack([patch, [[0.2, 0.2, 1.5]]]).astype(np.float32)
    keep = OutlierFilter(method=method, radius=0.01, min_neighbors=3).inliers(points)
    assert 500 not in keep
    assert keep.size > 450


def test_outlier_filter_validates():
    """Unknown methods and non-positive settings are refused with a message."""
    with pytest.raises(ValueError, match="outlier method"):
        OutlierFilter(method="median")
    with pytest.raises(ValueError, match="std_ratio"):
        OutlierFilter(std_ratio=0.0)


def test_voxel_downsample_bounds_density():
    """Voxel down-sampling keeps at most one point per voxel."""
    points = np.random.default_rng(3).random((5000, 3)).astype(np.float32) * 0.1
    out = voxel_downsample(points, 0.05)
    assert 1 <= out.shape[0] <= 27 and out.dtype == np.float32


def test_look_at_gives_an_optical_frame():
    """The synthetic camera helper: target straight ahead (+z), world up appears as -y."""
    t = look_at(np.array([0.0, -1.0, 0.0]), np.array([0.0, 0.0, 0.0]))
    np.testing.assert_allclose(t[:3, :3] @ [0, 1, 0], [0, 0, 1], atol=1e-12)
    np.testing.assert_allclose(t[:3, :3] @ [0, 0, 1], [0, -1, 0], atol=1e-12)


def test_mask_to_cloud_subset_is_reproducible_and_counts_all_pixels():
    """max_points caps the back-projected pixels (seeded subset) but n_valid counts every valid one."""
    depth = np.full((50, 60), 1.0, np.float32)
    rgb = np.zeros((50, 60, 3), np.uint8)
    mask = np.ones((50, 60), bool)
    intr = Intrinsics(50.0, 50.0, 30.0, 25.0, 60, 50)
    a, _, n = mask_to_cloud(mask, depth, rgb, intr, 100, np.random.default_rng(5))
    b, _, _ = mask_to_cloud(mask, depth, rgb, intr, 100, np.random.default_rng(5))
    assert a.shape == (100, 3) and n == 3000
    np.testing.assert_array_equal(a, b)
