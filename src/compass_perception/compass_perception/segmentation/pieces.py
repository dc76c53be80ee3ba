"""Pieces of one object seen apart: same-hue regions whose gap in the image is hidden, not seen empty.

An object often shows as two or more regions with nothing of it visible in between: a knife or a
hammer's handle runs behind a can, a bowl's inside is cut off by a stereo shadow, a spoon's or a
clamp's thin neck is lost in the depth noise. Region growing cannot join them (no neighbouring points),
and the pieces are too large for `regions.join_fragments`. Two things tell such pieces from two objects:
they have one hue, and the camera does not see through the gap between them. Along the image segment
joining their nearest cells, a gap cell either shows something nearer than the segment joining the two
pieces' points (an occluder), no depth at all (a shadow or dropout), or the surface farther away that
the camera sees past an empty gap (the table between two objects). Pieces are joined when their hues
agree and the gap is hidden, or when it is seen empty but very short.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from compass_perception.segmentation.regions import hue_distance, smallest_joined


@dataclass(frozen=True)
class PairFeatures:
    """What `pair_features` measures of two regions (labels a < b of the low-resolution label image)."""

    a: int
    b: int
    gap_cells: float  # image distance (grid cells) between the nearest cells
    gap_m: float  # 3D distance (m) between the points of those cells
    hue: float  # Lab a-b distance between the regions' median a-b
    chroma: float  # the smaller of their median a-b lengths
    lightness: float  # difference of median L
    hidden: float  # share of the gap cells nearer than the joining segment or without depth
    seen_past: float  # share of the gap cells farther than the joining segment
    other: float  # share of the gap cells that belong to a third region
    tops: tuple[float, float]  # highest point (m above the table) of each region


def _nearest_cells(mask_a: np.ndarray, dist_a: np.ndarray, cells_b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(row, col) of the cell of b nearest to a, and of the cell of a nearest to that one."""
    pb = cells_b[int(np.argmin(dist_a[cells_b[:, 0], cells_b[:, 1]]))]
    cells_a = np.argwhere(mask_a)
    pa = cells_a[int(np.argmin(((cells_a - pb) ** 2).sum(axis=1)))]
    return pa, pb


def gap_cells(low: np.ndarray, grid: np.ndarray, a: int, b: int, pa: np.ndarray, pb: np.ndarray,
              margin: float) -> tuple[float, float, float]:
    """Shares (hidden, seen past, third region) of the cells on the image segment pa-pb outside a and b.

    A cell is hidden when its depth is nearer than the straight 3D segment joining pa's and pb's points
    (at that cell's share of the way) by more than `margin`, or invalid; seen past when farther by more
    than `margin`.
    """
    n = int(np.abs(pb - pa).max()) + 1
    t = np.linspace(0.0, 1.0, n)
    rows = np.round(pa[0] + t * (pb[0] - pa[0])).astype(np.int64)
    cols = np.round(pa[1] + t * (pb[1] - pa[1])).astype(np.int64)
    lab = low[rows, cols]
    gap = (lab != a) & (lab != b)
    if not gap.any():
        return 1.0, 0.0, 0.0
    za, zb = float(grid[pa[0], pa[1], 2]), float(grid[pb[0], pb[1], 2])
    z_line = za + t[gap] * (zb - za)
    z = grid[rows[gap], cols[gap], 2]
    with np.errstate(invalid="ignore"):
        hidden = ~np.isfinite(z) | (z < z_line - margin)
        past = z > z_line + margin
    other = lab[gap] > 0
    return float(hidden.mean()), float(past.mean()), float(other.mean())


def pair_features(low: np.ndarray, grid: np.ndarray, lab: np.ndarray, height: np.ndarray, max_gap: int,
                  margin: float = 0.005) -> list[PairFeatures]:
    """Features of every pair of regions of `low` (h, w) (0 none, k > 0 region k) within max_gap cells.

    grid (h, w, 3) the strided points (NaN invalid), lab (h, w, 3) their Lab colour, height (h, w) their
    height above the table.
    """
    n = int(low.max())
    if n < 2:
        return []
    masks = [low == k for k in range(1, n + 1)]
    dists = [cv2.distanceTransform((~m).astype(np.uint8), cv2.DIST_L2, 3) for m in masks]
    ab = [np.median(lab[m][:, 1:], axis=0) for m in masks]
    light = [float(np.median(lab[m][:, 0])) for m in masks]
    tops = [float(np.nanmax(height[m])) for m in masks]
    out = []
    for i in range(n):
        near = dists[i] <= max_gap
        for j in range(i + 1, n):
            cells_j = np.argwhere(masks[j] & near)
            if not len(cells_j):
                continue
            pa, pb = _nearest_cells(masks[i], dists[i], cells_j)
            hidden, past, other = gap_cells(low, grid, i + 1, j + 1, pa, pb, margin)
            out.append(PairFeatures(
                a=i + 1, b=j + 1, gap_cells=float(np.hypot(*(pb - pa))),
                gap_m=float(np.linalg.norm(grid[pa[0], pa[1]] - grid[pb[0], pb[1]])),
                hue=float(hue_distance(ab[i], ab[j])), chroma=float(min(np.hypot(*ab[i]), np.hypot(*ab[j]))),
                lightness=abs(light[i] - light[j]), hidden=hidden, seen_past=past, other=other,
                tops=(tops[i], tops[j])))
    return out


def one_object(p: PairFeatures, level_gap: float, occluded_gap: float, chroma: float, lightness: float = 12.0,
               past_share: float = 0.1, hidden_share: float = 0.8, occluder_share: float = 0.5) -> bool:
    """Whether two regions apart in the image are pieces of one object (`pair_features` p).

    Their colours agree (median a-b within `chroma`, median L within `lightness`: the pieces of a
    shaded object differ in lightness by less than two objects of a palette do), they do not touch
    (touching regions were kept apart by region growing for a reason), they are of like height (tops
    within a factor of two, or within 1.5 cm for flat ones: a flat tool lying against a box has the
    box's foot level with it, but not its top), the camera sees past at most `past_share` of the gap,
    and either
      - the gap is hidden (at least `hidden_share` of it nearer or without depth) by a third region
        (at least `occluder_share` of it) and the pieces' points are at most `occluded_gap` apart: a
        handle running behind a can, or
      - the pieces are at most `level_gap` apart: a neck lost in the table plane's noise, a shadowed
        band.
    """
    if p.gap_cells < 1.5 or p.hue > chroma or p.lightness > lightness or p.seen_past > past_share:
        return False
    low, high = sorted(p.tops)
    if not (low >= 0.5 * high or high - low <= 0.015):
        return False
    if p.hidden >= hidden_share and p.other >= occluder_share:
        return p.gap_m <= occluded_gap
    return p.gap_m <= level_gap


def join_pieces(low: np.ndarray, grid: np.ndarray, lab: np.ndarray, height: np.ndarray, fx: float, stride: int,
                level_gap: float, occluded_gap: float, chroma: float) -> np.ndarray:
    """The label image `low` (h, w) (0 none, k > 0 region k, largest first) with pieces of one object joined.

    Pairs within `occluded_gap` (m, as grid cells at the nearest region's depth) are tested with
    `one_object`; joined pieces (chains too) take one label, and the labels are ranked by size again.
    grid (h, w, 3) the points, lab (h, w, 3) their Lab colour, height (h, w) their height above the table,
    fx the full-resolution focal length (pixels), stride the grid's pixel stride.
    """
    n = int(low.max())
    if n < 2 or max(level_gap, occluded_gap) <= 0:
        return low
    z_near = float(np.nanmin(grid[..., 2][low > 0]))
    max_gap = int(np.ceil(max(level_gap, occluded_gap) * fx / (stride * z_near)))
    joins = [(p.a, p.b) for p in pair_features(low, grid, lab, height, max_gap)
             if one_object(p, level_gap, occluded_gap, chroma)]
    if not joins:
        return low
    lut = smallest_joined(n + 1, *zip(*joins, strict=True))
    joined = lut[low]
    ids, counts = np.unique(joined[joined > 0], return_counts=True)
    rank = np.zeros(n + 1, low.dtype)
    rank[ids[np.argsort(-counts, kind="stable")]] = np.arange(1, len(ids) + 1)
    return rank[joined]
