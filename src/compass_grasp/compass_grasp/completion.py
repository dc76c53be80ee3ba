"""Amodal completion of a single-view object cloud by extrusion to its support plane (objects rest on tables).

A camera sees an object's top and the faces turned to it; the far faces, which an antipodal grasp needs,
are hidden. Assuming the object fills the space between what is seen and the table (a prism under its
visible surface), its outline is known: the boundary of its footprint on the plane. Walls of points are
added along that boundary, from the table up to the highest seen point of each footprint cell, under
the cell's outermost seen point. This is exact for boxes and upright cylinders and conservative for
overhangs (the space under a mug's handle is treated as full, so no finger is placed there), except
where the camera saw past a wall (the table seen under a spout): such walls are left out.

Each wall point comes with its normal: horizontal, pointing out of the footprint (minus the gradient of
the footprint occupancy smoothed over about a cell). Estimating it from the cloud instead mixes the wall
with the seen top within the normal radius, which on a flat object (a fork, a toothbrush lying on the
table) tilts every side normal upwards and leaves no antipodal pair across it. The wall levels run
from half a cell under each column's top down to half a cell above the table, at most a cell apart, so
that a low object keeps a contact level near its top, where fingers closing on it still clear the table.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from scipy.ndimage import binary_fill_holes, gaussian_filter
from scipy.spatial import cKDTree

from compass_grasp.antipodal import perpendicular


def _plane_basis(normal: np.ndarray) -> np.ndarray:
    e1 = perpendicular(normal[None])[0]
    return np.stack([e1, np.cross(normal, e1)])  # (2, 3)


class Walls(NamedTuple):
    """What extrude_to_plane adds: wall points and, per point, its source, normal and depth under the top."""

    points: np.ndarray  # (K, 3)
    source: np.ndarray  # (K,) index of the seen point whose footprint cell the wall extends (its highest)
    normals: np.ndarray  # (K, 3) outward unit normals parallel to the plane (NaN where the footprint gives none)
    depth: np.ndarray  # (K,) how far under the highest seen point of its cell the wall point is (metres)


def extrude_to_plane(
    points: np.ndarray,
    plane: np.ndarray,
    spacing: float = 0.004,
    camera: np.ndarray | None = None,
    observed: np.ndarray | None = None,
) -> Walls:
    """Wall points along the footprint boundary of `points` (M, 3), down to `plane` (a, b, c, d), unit normal up.

    Args:
        points: (M, 3) the seen points of one object.
        plane: (4,) support plane, normal towards the object.
        spacing: footprint cell size and vertical spacing of the wall points (metres).
        camera: (3,) the camera centre that saw `observed`, to carve walls the camera saw through.
        observed: (K, 3) everything that camera saw (the object, the table, other objects). A wall point
            the camera saw past, together with the space half a cell around it (seen_through), is free
            space and left out: the table seen under a spout or a handle.

    Returns:
        Walls: the new points; for each, the index of the seen point whose footprint cell it extends
        (the highest point of that cell), so that per-point values (affordance) can be carried over;
        their outward unit normals, parallel to the plane (NaN where the footprint gives no direction,
        e.g. a single isolated cell); and their depth under that highest point. New points closer than
        spacing / 2 to a seen point are left out.
    """
    points = np.asarray(points, dtype=np.float64)
    normal, offset = np.asarray(plane[:3], dtype=np.float64), float(plane[3])
    none = Walls(np.zeros((0, 3)), np.zeros(0, dtype=np.int64), np.zeros((0, 3)), np.zeros(0))
    if points.shape[0] == 0:
        return none
    height = points @ normal + offset
    basis = _plane_basis(normal)
    uv = points @ basis.T  # (M, 2) footprint coordinates
    cell = np.floor(uv / spacing).astype(np.int64)
    lo = cell.min(axis=0) - 1
    cell -= lo
    shape = tuple(cell.max(axis=0) + 2)
    flat = cell[:, 0] * shape[1] + cell[:, 1]
    # Highest seen point per footprint cell (sort by height, the last write per cell wins).
    order = np.argsort(height, kind="stable")
    top = np.full(shape[0] * shape[1], -1, dtype=np.int64)
    top[flat[order]] = order
    # Cells with no seen point inside the footprint are gaps in the sampling, not holes through the
    # object (a wall there would face into the object); filled, only the outline carries walls.
    occupied = binary_fill_holes((top >= 0).reshape(shape))
    padded = np.pad(occupied, 1)
    inner = padded[:-2, 1:-1] & padded[2:, 1:-1] & padded[1:-1, :-2] & padded[1:-1, 2:]
    boundary = np.flatnonzero((occupied & ~inner).reshape(-1))
    source = top[boundary]
    tops = np.maximum(height[source], 0.0)
    keep = tops >= spacing
    # Levels from half a cell under the column's top down to half a cell above the table, at most a cell apart.
    counts = np.where(keep, np.ceil(np.maximum(tops - spacing, 0.0) / spacing).astype(np.int64) + 1, 0)
    boundary, source, counts, tops = boundary[keep], source[keep], counts[keep], tops[keep]
    if boundary.size == 0:
        return none
    # Outward = down the gradient of the smoothed footprint (axis 0 runs along basis[0], axis 1 along basis[1]).
    gu, gv = np.gradient(gaussian_filter(occupied.astype(np.float64), sigma=1.0, mode="constant"))
    out2 = -np.stack([gu.reshape(-1)[boundary], gv.reshape(-1)[boundary]], axis=1)
    length = np.linalg.norm(out2, axis=1, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        out2 = np.where(length > 1e-6, out2 / length, np.nan)
    # Each wall stands under the outermost seen point of its cell (along the outward direction), not at
    # the cell centre: where the seen edge is, the hidden face is too, to within the sampling.
    slot = np.full(shape[0] * shape[1], -1, dtype=np.int64)
    slot[boundary] = np.arange(boundary.size)
    mine = np.flatnonzero(slot[flat] >= 0)
    outward = np.nan_to_num(np.einsum("ij,ij->i", uv[mine], out2[slot[flat[mine]]]), nan=0.0)
    best = np.zeros(boundary.size, dtype=np.int64)
    order = np.lexsort((outward, slot[flat[mine]]))  # by cell, then outwardness: the last of a cell wins
    best[slot[flat[mine[order]]]] = mine[order]
    column = np.repeat(np.arange(boundary.size), counts)
    rank = np.arange(column.size) - np.repeat(np.cumsum(counts) - counts, counts)  # 0 at the top of a column
    step = np.divide(tops - spacing, counts - 1, out=np.zeros(boundary.size), where=counts > 1)
    level = tops[column] - 0.5 * spacing - rank * step[column]
    # The outermost seen point is on average half a sample gap inside the true edge: move the wall out by that.
    tree = cKDTree(points)
    sample_gap = float(np.median(tree.query(points, k=2)[0][:, 1])) if len(points) > 1 else 0.0
    foot = uv[best[column]] + 0.5 * sample_gap * np.nan_to_num(out2[column])
    walls = foot[:, :1] * basis[0] + foot[:, 1:] * basis[1] + (level - offset)[:, None] * normal
    out = out2[column, :1] * basis[0] + out2[column, 1:] * basis[1]
    near, _ = tree.query(walls, k=1, distance_upper_bound=spacing / 2)
    fresh = ~np.isfinite(near)
    if camera is not None and observed is not None and len(observed):
        fresh &= ~seen_through(walls, np.asarray(camera, dtype=np.float64), np.asarray(observed, np.float64), spacing)
    return Walls(walls[fresh], source[column][fresh], out[fresh], (tops[column] - level)[fresh])


def seen_through(points: np.ndarray, camera: np.ndarray, observed: np.ndarray, spacing: float) -> np.ndarray:
    """(P,) bool: the camera saw past each point, and past the space half a cell around it.

    "Past" a direction: an observed point within a quarter of `spacing` sideways (at the point's range)
    lies more than `spacing` farther from the camera. The point and four points half a cell to its sides
    (across the ray) must all be seen past, so that a wall standing just outside an object's silhouette,
    where the table beside the object shows, is kept: only walls inside a see-through region go.
    """
    rays = points - camera
    ranges = np.linalg.norm(rays, axis=1)
    unit = rays / np.maximum(ranges, 1e-9)[:, None]
    seen_dir = observed - camera
    seen_range = np.linalg.norm(seen_dir, axis=1)
    seen_unit = seen_dir / np.maximum(seen_range, 1e-9)[:, None]
    # Only the observed points in the cone of directions the points span (plus the probes' reach) matter.
    axis = unit.mean(axis=0)
    axis /= max(float(np.linalg.norm(axis)), 1e-12)
    reach = float(np.arccos(np.clip(unit @ axis, -1.0, 1.0)).max()) + float((spacing / np.maximum(ranges, 1e-9)).max())
    near = seen_unit @ axis >= np.cos(min(reach, np.pi))
    seen_unit, seen_range, observed = seen_unit[near], seen_range[near], observed[near]
    out = np.zeros(len(points), dtype=bool)
    if not len(observed):
        return out
    tree = cKDTree(seen_unit)
    side1 = perpendicular(unit)
    side2 = np.cross(unit, side1)
    angle = 0.25 * spacing / np.maximum(ranges, 1e-9)
    out[:] = True
    for offset in (0.0, side1, -side1, side2, -side2):
        probe = rays + 0.5 * spacing * offset
        probe /= np.linalg.norm(probe, axis=1, keepdims=True)
        dist, idx = tree.query(probe, k=8, distance_upper_bound=float(angle.max()))
        hit = np.isfinite(dist) & (dist <= angle[:, None])
        behind = np.where(hit, seen_range[np.minimum(idx, len(observed) - 1)], -np.inf)
        out &= (behind > ranges[:, None] + spacing).any(axis=1)
    return out
