"""Geometric segmentation, the weight-free default: workspace crop, RANSAC support plane, DBSCAN clusters.

Works on metric depth only. Clustering runs on every ``pixel_stride``-th pixel (for speed at 1280x720);
the cluster labels are then carried back to full resolution inside each cluster's box, where a pixel
joins a cluster when its own point is in the workspace, above the plane, and its low-resolution cell (or
a neighbouring cell) belongs to that cluster.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
import open3d as o3d
from scipy.spatial import cKDTree

from compass_perception.backproject import backproject_image
from compass_perception.camera import Intrinsics
from compass_perception.plane_fit import ransac_plane
from compass_perception.segmentation.base import SegmentMask
from compass_perception.visualize import project


@dataclass(frozen=True)
class Workspace:
    """Axis-aligned box in the camera optical frame (metres) that may hold the support surface and objects."""

    x_min: float = -1.0
    x_max: float = 1.0
    y_min: float = -1.0
    y_max: float = 1.0
    z_min: float = 0.1
    z_max: float = 2.0

    def __post_init__(self) -> None:
        for axis in "xyz":
            lo, hi = getattr(self, f"{axis}_min"), getattr(self, f"{axis}_max")
            if not (np.isfinite(lo) and np.isfinite(hi) and lo < hi):
                raise ValueError(f"workspace {axis}_min ({lo}) must be finite and < {axis}_max ({hi})")

    def contains(self, xyz: np.ndarray) -> np.ndarray:
        """Boolean (...,) for points xyz (..., 3); NaN points are outside."""
        with np.errstate(invalid="ignore"):
            return (
                (xyz[..., 0] >= self.x_min)
                & (xyz[..., 0] <= self.x_max)
                & (xyz[..., 1] >= self.y_min)
                & (xyz[..., 1] <= self.y_max)
                & (xyz[..., 2] >= self.z_min)
                & (xyz[..., 2] <= self.z_max)
            )


@dataclass(frozen=True)
class GeometricConfig:
    """Settings of the geometric segmenter (distances in metres)."""

    # Clustering uses every pixel_stride-th pixel in u and v (masks are still full resolution);
    # 0 picks width // 320 (4 at 1280x720, 2 at 640x480), which bounds the clustering cost.
    pixel_stride: int = 0
    # RANSAC inlier distance of the support plane; points higher than this above it are object points.
    plane_distance: float = 0.01
    plane_iterations: int = 200
    # RANSAC scores its hypotheses on at most this many points (a seeded subset) to bound its cost.
    plane_max_points: int = 30000
    # DBSCAN neighbourhood radius and minimum neighbours of a core point.
    cluster_eps: float = 0.02
    cluster_min_neighbors: int = 10
    # Clusters covering fewer full-resolution pixels are dropped as noise.
    min_cluster_pixels: int = 200
    max_clusters: int = 32
    seed: int = 0
    # A cluster whose lowest point is higher than this above the plane, with the space under it seen
    # empty, is an overhanging part whose link to its object is hidden (a kettle's handle, a pan's
    # grip): it joins the nearest cluster within attach_distance. 0 turns this off.
    overhang_height: float = 0.02
    attach_distance: float = 0.05

    def __post_init__(self) -> None:
        if self.pixel_stride < 0 or self.pixel_stride > 16:
            raise ValueError(f"pixel_stride must be in [0, 16] (0 = automatic), got {self.pixel_stride}")
        for name in ("plane_distance", "cluster_eps"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)}")
        for name in ("overhang_height", "attach_distance"):
            if not (np.isfinite(getattr(self, name)) and getattr(self, name) >= 0):
                raise ValueError(f"{name} must be >= 0 (0 = off), got {getattr(self, name)}")
        for name in ("plane_iterations", "cluster_min_neighbors", "min_cluster_pixels", "max_clusters"):
            if getattr(self, name) < 1:
                raise ValueError(f"{name} must be >= 1, got {getattr(self, name)}")
        if self.plane_max_points < 3:
            raise ValueError(f"plane_max_points must be >= 3, got {self.plane_max_points}")


def fit_support_plane(points: np.ndarray, config: GeometricConfig) -> np.ndarray:
    """Plane (4,) [a, b, c, d] with unit normal, oriented so the camera (origin) has positive distance."""
    plane, _ = ransac_plane(points, config.plane_distance, config.plane_iterations, config.seed,
                            max_score_points=config.plane_max_points)
    return -plane if plane[3] < 0 else plane


def attach_overhangs(labels: np.ndarray, points: np.ndarray, plane: np.ndarray, seen_depth: np.ndarray,
                     intrinsics: Intrinsics, stride: int, config: GeometricConfig) -> np.ndarray:
    """Merge clusters that hang in the air, with free space seen beneath them, into their nearest neighbour.

    Objects rest on the support plane. A cluster whose lowest point is more than `overhang_height` above
    it, and under which the camera sees empty space (at the points half-way down from the cluster to the
    plane, the depth image shows a surface farther away than those points, so the camera looks past
    them), is a part whose connection to its object is out of sight or thinner than the clustering
    radius. A cluster that floats because something nearer the camera hides its lower part fails that
    test (the depth there is nearer) and stays an object of its own.

    Args:
        labels: (P,) DBSCAN labels of `points` (-1 noise).
        points: (P, 3) foreground points, camera frame.
        plane: (4,) support plane, unit normal towards the camera.
        seen_depth: (h, w) the strided depth grid the points came from (z, metres; NaN invalid).
        intrinsics: full-resolution intrinsics of the depth image.
        stride: the grid's pixel stride (grid pixel = full-resolution pixel / stride).
        config: overhang_height, attach_distance and cluster_eps (the depth margin is half of it).

    Returns:
        labels in which each part and the cluster it joins share one label (chains and mutual joins too).
    """
    if config.overhang_height <= 0 or labels.max(initial=-1) < 1:
        return labels
    normal, offset = plane[:3].astype(np.float64), float(plane[3])
    height = points.astype(np.float64) @ normal + offset
    ids = np.unique(labels[labels >= 0])
    trees: dict[int, cKDTree] = {}  # built only when a floating cluster needs its gaps (rare)
    host_of: dict[int, int] = {}
    h, w = seen_depth.shape
    for k in ids:
        member = labels == k
        if height[member].min() <= config.overhang_height:
            continue  # it reaches down to the table: an object of its own
        # Half-way down from each point to the plane: seen through (farther surface) or hidden?
        mid = points[member].astype(np.float64) - 0.5 * height[member, None] * normal
        uv = np.round(project(mid, intrinsics) / stride)  # NaN behind the camera
        with np.errstate(invalid="ignore"):
            ok = (uv[:, 0] >= 0) & (uv[:, 0] < w) & (uv[:, 1] >= 0) & (uv[:, 1] < h)
        if not ok.any():
            continue
        seen = seen_depth[uv[ok, 1].astype(np.int64), uv[ok, 0].astype(np.int64)]
        with np.errstate(invalid="ignore"):
            past = seen > mid[ok, 2] + config.cluster_eps / 2
            hidden = seen < mid[ok, 2] - config.cluster_eps / 2
        if past.sum() <= hidden.sum():
            continue  # the space below is hidden by something nearer: maybe an occluded object
        for j in ids:
            if j not in trees:
                trees[j] = cKDTree(points[labels == j])
        gaps = {j: float(trees[j].query(points[member], k=1)[0].min()) for j in ids if j != k}
        host = min(gaps, key=gaps.get, default=None)
        if host is not None and gaps[host] <= config.attach_distance:
            host_of[int(k)] = int(host)
    if not host_of:
        return labels
    # Each part and its host are one object: union-find over the joins (chains and mutual joins included).
    root = {int(k): int(k) for k in ids}

    def find(k: int) -> int:
        while root[k] != k:
            root[k] = root[root[k]]
            k = root[k]
        return k

    for k, host in host_of.items():
        a, b = find(k), find(host)
        root[max(a, b)] = min(a, b)
    out = labels.copy()
    for k in ids:  # parts, and hosts that joined a part's chain, take the chain's label
        out[labels == k] = find(int(k))
    return out


class GeometricSegmenter:
    """Weight-free segmenter: one mask per depth cluster standing on the dominant plane."""

    name = "geometric"

    def __init__(self, config: GeometricConfig | None = None, workspace: Workspace | None = None) -> None:
        self.config = config or GeometricConfig()
        self.workspace = workspace or Workspace()
        self.last_plane: np.ndarray | None = None

    def _foreground(self, xyz: np.ndarray, plane: np.ndarray) -> np.ndarray:
        """Boolean (...,): point xyz (..., 3) is in the workspace and above the plane."""
        with np.errstate(invalid="ignore"):
            height = xyz @ plane[:3].astype(np.float32) + np.float32(plane[3])
            return self.workspace.contains(xyz) & (height > self.config.plane_distance)

    def segment(
        self, rgb: np.ndarray, depth_m: np.ndarray | None, intrinsics: Intrinsics
    ) -> list[SegmentMask]:
        """Masks (H, W) bool of the clusters above the support plane; label "object", score 1.0."""
        if depth_m is None:
            raise ValueError("the geometric segmenter needs a depth image (depth source 'sensor' or "
                             "'depth_anything'); none was given")
        cfg = self.config
        height, width = depth_m.shape
        s = cfg.pixel_stride or max(1, width // 320)
        min_points = max(1, cfg.min_cluster_pixels // (s * s))
        grid = backproject_image(depth_m, intrinsics, s)  # (h, w, 3), NaN where invalid
        inside = self.workspace.contains(grid)
        points = grid[inside]
        self.last_plane = None
        if points.shape[0] < 3:
            return []
        plane = fit_support_plane(points, cfg)
        self.last_plane = plane
        fg_low = inside & self._foreground(grid, plane)
        fg_points = grid[fg_low]
        if fg_points.shape[0] < min_points:
            return []
        cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(fg_points.astype(np.float64)))
        labels = np.asarray(cloud.cluster_dbscan(cfg.cluster_eps, cfg.cluster_min_neighbors), dtype=np.int64)
        labels = attach_overhangs(labels, fg_points, plane, grid[..., 2], intrinsics, s, cfg)
        ids, counts = np.unique(labels[labels >= 0], return_counts=True)
        keep = counts >= min_points
        ids, counts = ids[keep], counts[keep]
        order = np.argsort(-counts, kind="stable")[: cfg.max_clusters]
        # Low-resolution label image: 0 = none, k + 1 = k-th kept cluster (largest first).
        remap = np.zeros(labels.max() + 2, dtype=np.uint16)
        remap[ids[order] + 1] = np.arange(1, order.size + 1, dtype=np.uint16)
        low = np.zeros(fg_low.shape, dtype=np.uint16)
        low[fg_low] = remap[labels + 1]
        if s == 1:
            return [SegmentMask(low == k, "object", 1.0) for k in range(1, order.size + 1)]
        # A full-resolution pixel whose own cell is empty may take a neighbouring cell's label (border
        # pixels of the object that fell between strided samples).
        grown = cv2.dilate(low, np.ones((3, 3), np.uint8))
        own = np.repeat(np.repeat(low, s, axis=0), s, axis=1)[:height, :width]
        near = np.repeat(np.repeat(grown, s, axis=0), s, axis=1)[:height, :width]
        masks = []
        for k in range(1, order.size + 1):
            rows = np.flatnonzero((low == k).any(axis=1))
            cols = np.flatnonzero((low == k).any(axis=0))
            v0, v1 = max(0, (rows[0] - 1) * s), min(height, (rows[-1] + 2) * s)
            u0, u1 = max(0, (cols[0] - 1) * s), min(width, (cols[-1] + 2) * s)
            crop = depth_m[v0:v1, u0:u1]
            sub = Intrinsics(intrinsics.fx, intrinsics.fy, intrinsics.cx - u0, intrinsics.cy - v0,
                             u1 - u0, v1 - v0)
            fg = self._foreground(backproject_image(crop, sub), plane)
            own_c, near_c = own[v0:v1, u0:u1], near[v0:v1, u0:u1]
            label = np.where(own_c > 0, own_c, near_c)
            mask = np.zeros((height, width), dtype=bool)
            mask[v0:v1, u0:u1] = fg & (label == k)
            if mask.any():
                masks.append(SegmentMask(mask, "object", 1.0))
        return masks
