"""RANSAC plane fit that gives the same plane for the same points and seed, every run.

open3d's `PointCloud.segment_plane` scores its hypotheses on several threads, and even after
`open3d.utility.random.seed` two calls on one cloud can return different planes (measured here: 2
distinct planes in 20 calls). A slightly different table plane moves the segmentation's foreground cut
and the grasp planner's clearance, so one recorded frame could give a grasp on one run and none on the
next. This fit draws its hypotheses from a numpy generator, counts their inliers on a small seeded subset,
recounts the best few on up to `max_score_points` points (ties go to the first) and refits the winner by
least squares on its inliers, REFITS times.
"""

from __future__ import annotations

import numpy as np

#: Hypotheses scored per matrix product (bounds the (points, hypotheses) distance matrix).
CHUNK = 64
#: Every hypothesis is first counted on this many points (a seeded subset); the FINALISTS best are then
#: counted on the whole scoring set. Counting all of them on 30,000 points took 200 ms here, open3d 3 ms.
PRESCORE_POINTS = 1024
FINALISTS = 8
#: Least-squares refits, each on the previous plane's inliers: they make the plane depend on the
#: surface, not on which 3-point hypothesis won.
REFITS = 3


def in_plane_axes(normal: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two orthonormal axes (3,), (3,) spanning the plane perpendicular to the unit vector `normal`."""
    e1 = np.cross(normal, [1.0, 0.0, 0.0] if abs(normal[0]) < 0.9 else [0.0, 1.0, 0.0])
    e1 /= np.linalg.norm(e1)
    return e1, np.cross(normal, e1)


def _inlier_counts(points: np.ndarray, normal: np.ndarray, offset: np.ndarray, distance: float) -> np.ndarray:
    """(H,) number of `points` within `distance` of each plane (normal (H, 3), offset (H,))."""
    # counted along rows of the transposed (H, N) inliers: a bool sum down the columns is 3x slower
    return np.concatenate([
        np.ascontiguousarray((np.abs(points @ normal[k : k + CHUNK].T + offset[k : k + CHUNK]) <= distance).T)
        .sum(axis=1)
        for k in range(0, len(normal), CHUNK)
    ])


def ransac_plane(points: np.ndarray, distance: float, iterations: int, seed: int = 0,
                 max_score_points: int = 20000) -> tuple[np.ndarray, np.ndarray]:
    """Plane (4,) [a, b, c, d] with a unit normal, a.x + d = 0, and its inlier mask (N,) bool.

    Args:
        points: (N, 3) finite points, N >= 3.
        distance: inlier distance to the plane (m).
        iterations: 3-point hypotheses drawn.
        seed: the hypotheses' generator seed.
        max_score_points: hypotheses are counted on at most this many points (a seeded subset);
            the final inliers and the refit use all of them.

    Raises:
        ValueError: fewer than 3 points, non-finite points, or no hypothesis spans a plane (all
            points on a line).
    """
    pts = np.asarray(points, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] != 3 or pts.shape[0] < 3:
        raise ValueError(f"a plane fit needs (N >= 3, 3) points, got shape {pts.shape}")
    if not np.isfinite(pts).all():
        raise ValueError("a plane fit needs finite points (drop NaN/inf depth first)")
    if not (distance > 0 and iterations >= 1):
        raise ValueError(f"distance must be > 0 and iterations >= 1, got {distance}, {iterations}")
    rng = np.random.default_rng(seed)
    n = pts.shape[0]
    score = pts if n <= max_score_points else pts[np.sort(rng.choice(n, max_score_points, replace=False))]
    tri = pts[rng.integers(0, n, size=(iterations, 3))]  # (H, 3 corners, 3)
    normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    length = np.linalg.norm(normal, axis=1)
    spans = length > 1e-12
    if not spans.any():
        raise ValueError("no three sampled points span a plane (the points are collinear or repeated)")
    normal = normal[spans] / length[spans, None]
    offset = -np.einsum("hk,hk->h", normal, tri[spans, 0])
    pre = score if len(score) <= PRESCORE_POINTS else score[np.sort(rng.choice(len(score), PRESCORE_POINTS,
                                                                               replace=False))]
    finalists = np.sort(np.argsort(-_inlier_counts(pre, normal, offset, distance), kind="stable")[:FINALISTS])
    counts = _inlier_counts(score, normal[finalists], offset[finalists], distance)
    best = int(finalists[int(np.argmax(counts))])  # the first of equal counts
    plane = np.append(normal[best], offset[best])
    inliers = np.abs(pts @ plane[:3] + plane[3]) <= distance
    for _ in range(REFITS):  # least-squares refit: the smallest principal axis of the inliers
        if inliers.sum() < 3:
            break
        support = pts[inliers]
        centre = support.mean(axis=0)
        spread = support - centre
        refit = np.linalg.eigh(spread.T @ spread)[1][:, 0]  # the 3x3 scatter's smallest eigenvector
        if refit @ plane[:3] < 0:
            refit = -refit
        plane = np.append(refit, -refit @ centre)
        inliers = np.abs(pts @ plane[:3] + plane[3]) <= distance
    return plane, inliers
