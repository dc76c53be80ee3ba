"""Farthest-point sampling of point clouds: a fast open3d path and a slow numpy reference.

Both start from index ``start_index`` and add, one at a time, the point farthest (Euclidean) from the
points chosen so far, so on the same input they pick the same points (up to ties).
"""

from __future__ import annotations

import numpy as np
import open3d as o3d


def _check_points(points: np.ndarray, num_samples: int) -> np.ndarray:
    points = np.asarray(points)
    if points.ndim != 2 or points.shape[1] != 3:
        raise ValueError(f"points must be (N, 3), got shape {points.shape}")
    if points.shape[0] == 0:
        raise ValueError("cannot sample from an empty point cloud")
    if not np.isfinite(points).all():
        raise ValueError("points contain NaN or inf; remove invalid depth before sampling")
    if num_samples <= 0:
        raise ValueError(f"num_samples must be positive, got {num_samples}")
    return points


def farthest_point_sample_reference(points: np.ndarray, num_samples: int, start_index: int = 0) -> np.ndarray:
    """Indices (min(N, num_samples),) of a farthest-point sample of points (N, 3); slow numpy loop."""
    points = _check_points(points, num_samples).astype(np.float64)
    n = points.shape[0]
    if num_samples >= n:
        return np.arange(n)
    chosen = np.empty(num_samples, dtype=np.int64)
    chosen[0] = start_index
    nearest = np.full(n, np.inf)
    for i in range(1, num_samples):
        diff = points - points[chosen[i - 1]]
        np.minimum(nearest, np.einsum("ij,ij->i", diff, diff), out=nearest)
        chosen[i] = int(np.argmax(nearest))
    return chosen


def farthest_point_sample(points: np.ndarray, num_samples: int, start_index: int = 0) -> np.ndarray:
    """Sorted indices (min(N, num_samples),) of a farthest-point sample of points (N, 3).

    The set equals the reference's (which lists them in selection order). Uses open3d's legacy
    ``farthest_point_down_sample`` (about 10x faster than the numpy loop here; the tensor-API version
    is far slower, so it is not used). The legacy call returns points, not indices: each point carries
    its own index in the colour channel, which comes back exactly (float64).
    """
    points = _check_points(points, num_samples)
    n = points.shape[0]
    if num_samples >= n:
        return np.arange(n)
    cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points.astype(np.float64)))
    tags = np.zeros((n, 3))
    tags[:, 0] = np.arange(n)
    cloud.colors = o3d.utility.Vector3dVector(tags)
    sampled = cloud.farthest_point_down_sample(int(num_samples), int(start_index))
    return np.sort(np.rint(np.asarray(sampled.colors)[:, 0]).astype(np.int64))

