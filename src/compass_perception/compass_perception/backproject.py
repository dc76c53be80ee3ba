"""Back-projection of depth pixels to camera-frame points, and per-object cloud clean-up.

Convention (see camera.py): integer pixel (u, v) = (column, row) has its centre at (u, v) in the
intrinsics' frame (OpenCV), so x = (u - cx) z / fx, y = (v - cy) z / fy, z = depth in metres, in the
camera optical frame (x right, y down, z forward).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import open3d as o3d
from compass_common.camera import Intrinsics

OUTLIER_METHODS = ("statistical", "radius", "none")


def valid_depth(depth_m: np.ndarray) -> np.ndarray:
    """Boolean (H, W): finite, strictly positive depth."""
    with np.errstate(invalid="ignore"):
        return np.isfinite(depth_m) & (depth_m > 0)


def backproject_pixels(depth_m: np.ndarray, intrinsics: Intrinsics, v: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Points (N, 3) float32 in metres for pixel rows v (N,) and columns u (N,) of depth_m (H, W)."""
    z = depth_m[v, u].astype(np.float32)
    x = (u.astype(np.float32) - np.float32(intrinsics.cx)) * z / np.float32(intrinsics.fx)
    y = (v.astype(np.float32) - np.float32(intrinsics.cy)) * z / np.float32(intrinsics.fy)
    return np.stack([x, y, z], axis=1)


def backproject_image(depth_m: np.ndarray, intrinsics: Intrinsics, stride: int = 1) -> np.ndarray:
    """Organised points (H', W', 3) float32 for every stride-th pixel of depth_m (H, W); NaN where invalid.

    Entry [i, j] is the point of pixel (u, v) = (j * stride, i * stride).
    """
    if stride < 1:
        raise ValueError(f"stride must be >= 1, got {stride}")
    z = depth_m[::stride, ::stride].astype(np.float32)
    z = np.where(valid_depth(z), z, np.float32(np.nan))
    u = np.arange(0, depth_m.shape[1], stride, dtype=np.float32)
    v = np.arange(0, depth_m.shape[0], stride, dtype=np.float32)
    x = (u[None, :] - np.float32(intrinsics.cx)) * (z / np.float32(intrinsics.fx))
    y = (v[:, None] - np.float32(intrinsics.cy)) * (z / np.float32(intrinsics.fy))
    return np.stack([x, y, z], axis=-1)


def mask_to_cloud(
    mask: np.ndarray,
    depth_m: np.ndarray,
    rgb: np.ndarray,
    intrinsics: Intrinsics,
    max_points: int | None = None,
    rng: np.random.Generator | None = None,
) -> tuple[np.ndarray, np.ndarray, int]:
    """Points (N, 3) float32, colours (N, 3) uint8 of the mask (H, W) pixels with valid depth, and their count.

    With max_points, at most that many of those pixels (a uniform random subset drawn with rng, kept in
    image order) are back-projected; the returned count is still that of all valid mask pixels.
    """
    rows = np.flatnonzero(mask.any(axis=1))  # only the mask's box is searched: masks are small next to a frame
    cols = np.flatnonzero(mask.any(axis=0))
    if rows.size == 0:
        v = u = np.zeros(0, np.int64)
    else:
        box = (slice(rows[0], rows[-1] + 1), slice(cols[0], cols[-1] + 1))
        v, u = np.nonzero(mask[box] & valid_depth(depth_m[box]))
        v, u = v + rows[0], u + cols[0]
    n_valid = v.size
    if max_points is not None and n_valid > max_points:
        pick = uniform_subset(n_valid, max_points, rng if rng is not None else np.random.default_rng(0))
        v, u = v[pick], u[pick]
    return backproject_pixels(depth_m, intrinsics, v, u), rgb[v, u], n_valid


def uniform_subset(n: int, k: int, rng: np.random.Generator) -> np.ndarray:
    """Sorted indices of k of n items drawn uniformly without replacement (all n when n <= k)."""
    return np.sort(rng.choice(n, k, replace=False)) if n > k else np.arange(n)


@dataclass(frozen=True)
class OutlierFilter:
    """Per-object outlier removal (open3d).

    statistical: drop points whose mean distance to their ``nb_neighbors`` nearest neighbours exceeds
    the cloud's mean by ``std_ratio`` standard deviations (flying pixels at depth edges).
    radius: drop points with fewer than ``min_neighbors`` others within ``radius`` metres.
    """

    method: str = "statistical"
    nb_neighbors: int = 20
    std_ratio: float = 2.0
    radius: float = 0.01
    min_neighbors: int = 5

    def __post_init__(self) -> None:
        if self.method not in OUTLIER_METHODS:
            raise ValueError(f"outlier method must be one of {OUTLIER_METHODS}, got {self.method!r}")
        if self.nb_neighbors < 1 or self.min_neighbors < 1:
            raise ValueError("outlier nb_neighbors and min_neighbors must be >= 1")
        if self.std_ratio <= 0 or self.radius <= 0:
            raise ValueError("outlier std_ratio and radius must be > 0")

    def inliers(self, points: np.ndarray) -> np.ndarray:
        """Indices of the points (N, 3) that survive the filter."""
        if self.method == "none" or points.shape[0] <= self.nb_neighbors:
            return np.arange(points.shape[0])
        cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points.astype(np.float64)))
        if self.method == "statistical":
            _, keep = cloud.remove_statistical_outlier(self.nb_neighbors, self.std_ratio)
        else:
            _, keep = cloud.remove_radius_outlier(self.min_neighbors, self.radius)
        return np.asarray(keep, dtype=np.int64)


def voxel_downsample(points: np.ndarray, voxel_size: float) -> np.ndarray:
    """Points (N, 3) reduced to one (the centroid) per voxel of voxel_size metres; float32 (M, 3)."""
    if voxel_size <= 0:
        raise ValueError(f"voxel_size must be > 0, got {voxel_size}")
    if points.shape[0] == 0:
        return np.zeros((0, 3), np.float32)
    cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points.astype(np.float64)))
    return np.asarray(cloud.voxel_down_sample(voxel_size).points, dtype=np.float32)
