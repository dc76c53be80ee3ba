"""Amodal completion of a single-view object cloud by extrusion to its support plane (objects rest on tables).

A camera sees an object's top and the faces turned to it; the far faces, which an antipodal grasp needs,
are hidden. Assuming the object fills the space between what is seen and the table (a prism under its
visible surface), its outline is known: the boundary of its footprint on the plane. Walls of points are
added along that boundary, from the table up to the highest seen point of each footprint cell. This is
exact for boxes and upright cylinders and conservative for overhangs (the space under a mug's handle is
treated as full, so no finger is placed there).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree


def _plane_basis(normal: np.ndarray) -> np.ndarray:
    helper = np.array([1.0, 0.0, 0.0]) if abs(normal[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    e1 = np.cross(normal, helper)
    e1 /= np.linalg.norm(e1)
    return np.stack([e1, np.cross(normal, e1)])  # (2, 3)


def extrude_to_plane(points: np.ndarray, plane: np.ndarray, spacing: float = 0.004) -> tuple[np.ndarray, np.ndarray]:
    """Wall points along the footprint boundary of `points` (M, 3), down to `plane` (a, b, c, d), unit normal up.

    Args:
        points: (M, 3) the seen points of one object.
        plane: (4,) support plane, normal towards the object.
        spacing: footprint cell size and vertical spacing of the wall points (metres).

    Returns:
        new points (K, 3) and, for each, the index (K,) of the seen point whose footprint cell it extends
        (the highest point of that cell), so that per-point values (affordance) can be carried over.
        New points closer than spacing / 2 to a seen point are left out.
    """
    points = np.asarray(points, dtype=np.float64)
    normal, offset = np.asarray(plane[:3], dtype=np.float64), float(plane[3])
    if points.shape[0] == 0:
        return np.zeros((0, 3)), np.zeros(0, dtype=np.int64)
    height = points @ normal + offset
    uv = points @ _plane_basis(normal).T  # (M, 2) footprint coordinates
    cell = np.floor(uv / spacing).astype(np.int64)
    lo = cell.min(axis=0) - 1
    cell -= lo
    shape = tuple(cell.max(axis=0) + 2)
    flat = cell[:, 0] * shape[1] + cell[:, 1]
    # Highest seen point per footprint cell (sort by height, the last write per cell wins).
    order = np.argsort(height, kind="stable")
    top = np.full(shape[0] * shape[1], -1, dtype=np.int64)
    top[flat[order]] = order
    occupied = (top >= 0).reshape(shape)
    padded = np.pad(occupied, 1)
    inner = padded[:-2, 1:-1] & padded[2:, 1:-1] & padded[1:-1, :-2] & padded[1:-1, 2:]
    boundary = np.flatnonzero((occupied & ~inner).reshape(-1))
    source = top[boundary]
    tops = np.maximum(height[source], 0.0)
    counts = np.floor(tops / spacing).astype(np.int64)
    keep = counts > 0
    boundary, source, counts = boundary[keep], source[keep], counts[keep]
    if boundary.size == 0:
        return np.zeros((0, 3)), np.zeros(0, dtype=np.int64)
    column = np.repeat(np.arange(boundary.size), counts)
    level = (np.arange(column.size) - np.repeat(np.cumsum(counts) - counts, counts) + 0.5) * spacing
    cu = (boundary // shape[1] + lo[0] + 0.5) * spacing
    cv = (boundary % shape[1] + lo[1] + 0.5) * spacing
    basis = _plane_basis(normal)
    walls = cu[column, None] * basis[0] + cv[column, None] * basis[1] + (level - offset)[:, None] * normal
    near, _ = cKDTree(points).query(walls, k=1, distance_upper_bound=spacing / 2)
    fresh = ~np.isfinite(near)
    return walls[fresh], source[column][fresh]
