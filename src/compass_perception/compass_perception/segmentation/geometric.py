"""Geometric segmentation, the weight-free default: workspace crop, RANSAC support plane, region growing.

Works on metric depth only. Region growing runs on every ``pixel_stride``-th pixel (for speed at
1280x720); the region labels are then carried back to full resolution inside each cluster's box, where a pixel
joins a cluster when its own point is in the workspace, above the plane, and its low-resolution cell (or
a neighbouring cell) belongs to that cluster.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from compass_common.camera import Intrinsics
from scipy.spatial import cKDTree

from compass_perception.backproject import backproject_image, valid_depth
from compass_perception.segmentation.base import SegmentMask
from compass_perception.segmentation.boundary import DEFAULT_BOUNDARY_MODEL, BoundaryModel, boundary_inputs
from compass_perception.segmentation.merging import DEFAULT_MODEL, MergeModel, merge_regions, pair_features
from compass_perception.segmentation.pieces import join_pieces
from compass_perception.segmentation.regions import (
    absorb_small,
    edge_tests,
    grid_lab,
    grid_normals,
    hue_distance,
    join_fragments,
    neighbour_pairs,
    region_members,
    relabel,
    smallest_joined,
)
from compass_perception.segmentation.regions import regions as region_labels
from compass_perception.segmentation.support import TableFrame, select_support_plane, table_frame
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
    """Settings of the geometric segmenter (distances in metres, angles in degrees)."""

    # Region growing uses every pixel_stride-th pixel in u and v (masks are still full resolution);
    # 0 picks width // 320 (4 at 1280x720, 2 at 640x480), which bounds its cost.
    pixel_stride: int = 0
    # RANSAC inlier distance of the support plane; points higher than this above it are object points.
    plane_distance: float = 0.004
    plane_iterations: int = 200
    # RANSAC scores its hypotheses on at most this many points (a seeded subset) to bound its cost.
    plane_max_points: int = 30000
    # Planes peeled off one after another; the table is the largest within max_tilt_deg of up_hint
    # (camera optical frame), so a wall or a box larger than the table in view is not taken for it.
    plane_candidates: int = 3
    up_hint: tuple[float, float, float] = (0.0, -0.7071, -0.7071)
    max_tilt_deg: float = 60.0
    # Workspace box on the table (AnyGrasp-style lims), table frame: origin where the optical axis
    # meets the table, x along the camera's x, y away from the camera, height up. A region reaching
    # higher than box_height (a robot arm) is not on the table and is dropped, as is one whose base
    # lies outside the box or mostly over no table (beyond its edge).
    box_x_min: float = -0.6
    box_x_max: float = 0.6
    box_y_min: float = -0.6
    box_y_max: float = 0.6
    box_height: float = 0.4
    # Two neighbouring grid points are one surface when closer than cluster_eps plus gap_spacings
    # times the grid spacing at their depth and not folded inwards (concave) by more than concave_deg.
    # Across a colour edge (Lab distance > colour_distance; 0 = off) a fold of colour_concave_deg
    # separates them, and on the table's plane (the points table_chroma adds) the colour edge alone
    # does. The defaults over-segment (a two-coloured object in two regions) for merge_model to join;
    # without a merge model, colour_distance 0, concave_deg 25 and crease_chroma 5 keep more objects whole
    # at the cost of more merges (docs/perception.md).
    cluster_eps: float = 0.004
    gap_spacings: float = 2.0
    concave_deg: float = 20.0
    colour_distance: float = 15.0
    colour_concave_deg: float = 10.0
    # A concave crease is cut only where the hue changes across it by more than this (Lab a-b distance;
    # 0 = cut every crease): a handle of its mug's colour stays on the mug.
    crease_chroma: float = 0.0
    # Adjacent regions are joined where the learned region-merge model (`merging.MergeModel`, trained by
    # compass-train-merge on rendered clutter) says they are one object: "default" = the shipped model,
    # a folder = another one, "" = no merging.
    merge_model: str = "default"
    # The learned boundary cue (`boundary.BoundaryModel`, trained by compass-train-boundary on rendered clutter):
    # grid edges it gives a probability of one object below boundary_cut are cut, and its mean along each
    # region pair's boundary is one of merge_model's features. "default" = the shipped model, a folder =
    # another one, "" = none (then merge_model must be one trained without it).
    boundary_model: str = "default"
    boundary_cut: float = 0.3
    # On the table's plane hue is the cue: points within plane_distance of the table whose hue differs
    # from the table's (Lab a-b distance from its median) by more than this are object points too (the
    # flat blade of a spatula, a fork lying flat, thinner than the depth noise), and two neighbouring
    # such points whose hues differ by as much belong to different flat objects (0 = depth only).
    table_chroma: float = 12.0
    # On the table's plane, points darker or lighter than the table (Lab lightness from its median) by more
    # than this are object points too where they connect (4-neighbours, on the plane) to object points: a
    # dark wooden spoon on a light wooden table has the table's hue and half its points within the depth
    # noise. Only connected ones, so a shadow or a pattern alone on the table is no object (0 = off).
    table_lightness: float = 20.0
    # Regions covering fewer than absorb_pixels full-resolution pixels join the neighbour they border
    # most (the thin bands left at creases); regions under min_cluster_pixels are dropped as noise.
    absorb_pixels: int = 800
    # Regions under absorb_pixels not bordering a larger one join the larger region with the nearest
    # point within fragment_radius (pieces cut off at a depth step: a watch's strap). 0 = off.
    fragment_radius: float = 0.02
    min_cluster_pixels: int = 200
    max_clusters: int = 32
    seed: int = 0
    # A region whose lowest point is higher than this above the plane, with the space under it seen
    # empty, is an overhanging part whose link to its object is hidden or cut at a crease (a mug's or a
    # kettle's handle): it joins the nearest region within attach_distance. 0 turns this off.
    overhang_height: float = 0.02
    attach_distance: float = 0.05
    # Regions of one colour apart in the image are pieces of one object (`pieces.join_pieces`) when the
    # camera does not see past the gap between them: hidden by a nearer region and their points at most
    # occluded_gap apart (a handle behind a can), or level with them and at most piece_gap apart (a
    # spoon's neck lost in the table's noise). Colour: median Lab a-b within piece_chroma. 0 = off.
    piece_gap: float = 0.05
    occluded_gap: float = 0.10
    piece_chroma: float = 8.0

    def __post_init__(self) -> None:
        if self.pixel_stride < 0 or self.pixel_stride > 16:
            raise ValueError(f"pixel_stride must be in [0, 16] (0 = automatic), got {self.pixel_stride}")
        for name in ("plane_distance", "cluster_eps", "box_height"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)}")
        for name in ("overhang_height", "attach_distance", "gap_spacings", "colour_distance", "crease_chroma",
                     "table_chroma", "table_lightness", "fragment_radius", "piece_gap", "occluded_gap", "piece_chroma"):
            if not (np.isfinite(getattr(self, name)) and getattr(self, name) >= 0):
                raise ValueError(f"{name} must be >= 0 (0 = off), got {getattr(self, name)}")
        for name in ("max_tilt_deg", "concave_deg", "colour_concave_deg"):
            if not 0 <= getattr(self, name) <= 180:
                raise ValueError(f"{name} must be in [0, 180] degrees, got {getattr(self, name)}")
        for name in ("plane_iterations", "plane_candidates", "absorb_pixels", "min_cluster_pixels", "max_clusters"):
            if getattr(self, name) < 1:
                raise ValueError(f"{name} must be >= 1, got {getattr(self, name)}")
        if not 0.0 <= self.boundary_cut < 1.0:
            raise ValueError(f"boundary_cut must be in [0, 1) (0 = no cuts, the cue then only informs merging), "
                             f"got {self.boundary_cut}")
        if self.plane_max_points < 3:
            raise ValueError(f"plane_max_points must be >= 3, got {self.plane_max_points}")
        if not (self.box_x_min < self.box_x_max and self.box_y_min < self.box_y_max):
            raise ValueError(f"the table box needs box_x_min < box_x_max and box_y_min < box_y_max, got "
                             f"x [{self.box_x_min}, {self.box_x_max}], y [{self.box_y_min}, {self.box_y_max}]")
        hint = np.asarray(self.up_hint, np.float64)
        if hint.shape != (3,) or not np.isfinite(hint).all() or np.linalg.norm(hint) < 1e-6:
            raise ValueError(f"up_hint must be three finite numbers, not all zero, got {self.up_hint}")


def fit_support_plane(points: np.ndarray, config: GeometricConfig) -> np.ndarray:
    """The table plane (4,) [a, b, c, d], unit normal towards the camera (`support.select_support_plane`)."""
    return select_support_plane(points, config.plane_distance, config.plane_iterations, config.seed,
                                config.plane_max_points, config.plane_candidates, np.asarray(config.up_hint),
                                config.max_tilt_deg)[0]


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
        others = (labels >= 0) & ~member
        if not others.any():
            continue
        # the cluster holding the point nearest to this one, if within attach_distance
        gap, idx = cKDTree(points[others]).query(points[member], k=1, distance_upper_bound=config.attach_distance)
        if np.isfinite(gap).any():
            host_of[int(k)] = int(labels[others][idx[int(np.argmin(gap))]])
    if not host_of:
        return labels
    # Each part and its host are one object (chains and mutual joins included): the group's smallest label
    lut = smallest_joined(int(labels.max()) + 1, list(host_of), list(host_of.values()))
    return np.where(labels >= 0, lut[np.maximum(labels, 0)], labels)


def merge_contained(labels: np.ndarray, points: np.ndarray, pixels: np.ndarray, table: TableFrame,
                    ab: np.ndarray | None = None, share: float = 0.5, margin: float = 0.01, cell: float = 0.005,
                    lift: float = 0.02, border: float = 0.3) -> np.ndarray:
    """Labels (P,) where a region that is part of a larger one's volume joins it.

    The inner wall and bottom of a cup, a vase or a pot are cut from the outer wall wherever the rim is
    thinner than the grid or lost at the depth edge, and small pieces of an object's top or side are
    cut off at creases. Two objects cannot share table space unless one stands on the other, and a
    container's inside is seen through its opening. So a region joins a larger one when, for at least
    `share` of its points, either
      - its footprint (laid straight down onto the table, `cell`-metre raster) is inside the larger
        one's footprint hull and it reaches lower than the larger one's top by `margin` (one standing
        on top of another reaches no lower and stays apart), or
      - it is inside the larger one's convex hull in the image, farther from the camera (median depth)
        and no higher than its top plus `margin` (an object behind another one shows above it in the
        image, not inside it), or
      - it does not reach the table (its lowest point is more than `lift` above it), is farther from
        the camera, its top is level with the larger one's (within `margin`), and at least `border` of
        its outline runs along the larger one: a container's far inner wall, held up by the container
        and ending at the same rim, or
      - the two close a container's opening between them (`rim_closed`; either may be the larger).

    Args:
        labels: (P,) region labels of `points` (-1 none).
        points: (P, 3) foreground points, camera frame.
        pixels: (P, 2) their (row, column) on the grid.
        table: the support plane's frame.
        ab: (P, 2) Lab a-b of the points, or None (no colour): a container's inside has its outer
            wall's hue (`rim_closed`).
        share: share of a region's points that must lie inside the larger one's hull.
        margin: height margin (m) of the tops' comparisons.
        cell: footprint raster cell (m).
        lift: height (m) above which a region does not reach the table.
        border: share of the outline that must run along the larger region.
    """
    ids, counts = np.unique(labels[labels >= 0], return_counts=True)
    if len(ids) < 2:
        return labels
    height = table.height(points)
    x, y = table.local(points)
    foot = np.stack([(y - y.min()) / cell, (x - x.min()) / cell], axis=1).astype(np.int32)  # (row, col)
    views = [(pixels.astype(np.int32), (int(pixels[:, 0].max()) + 1, int(pixels[:, 1].max()) + 1)),
             (foot, (int(foot[:, 0].max()) + 1, int(foot[:, 1].max()) + 1))]
    order = ids[np.argsort(-counts, kind="stable")]  # largest first: hosts before their contents
    stats = {}
    cells = {}  # per region, its points' (rows, columns) on the grid and in the footprint raster
    kernel = np.ones((5, 5), np.uint8)  # "along": within two grid cells
    for k in order:
        member = labels == k
        cells[int(k)] = ((pixels[member, 0], pixels[member, 1]), (foot[member, 0], foot[member, 1]))
        hulls = []
        for coords, shape in views:
            hull = np.zeros(shape, np.uint8)
            cv2.fillConvexPoly(hull, cv2.convexHull(coords[member][:, ::-1]), 1)
            hulls.append(hull)
        area = np.zeros(views[0][1], np.uint8)
        area[pixels[member, 0], pixels[member, 1]] = 1
        outline = area & ~cv2.erode(area, np.ones((3, 3), np.uint8))
        stats[int(k)] = (member, hulls, float(np.median(points[member, 2])), float(height[member].min()),
                         float(height[member].max()), cv2.dilate(area, kernel), outline,
                         np.median(ab[member], axis=0) if ab is not None else None)
    host_of = {int(k): int(k) for k in ids}
    for rank, k in enumerate(order[1:], start=1):
        _, _, depth, low, top, _, outline, _ = stats[int(k)]
        on_grid, on_foot = cells[int(k)]
        for host in order[:rank]:
            _, (image_hull, foot_hull), host_depth, _, host_top, host_near, _, _ = stats[int(host)]
            seen_inside = (image_hull[on_grid].mean() >= share and depth > host_depth and top <= host_top + margin)
            stands_inside = foot_hull[on_foot].mean() >= share and low < host_top - margin
            held_inside = (low > lift and depth > host_depth and abs(top - host_top) <= margin
                           and (outline & host_near).sum() >= border * max(int(outline.sum()), 1))
            if seen_inside or stands_inside or held_inside or rim_closed(stats[int(k)], stats[int(host)], pixels,
                                                                          foot, height, margin):
                host_of[int(k)] = host_of[int(host)]
                break
    return relabel(labels, host_of)


def rim_closed(a: tuple, b: tuple, pixels: np.ndarray, foot: np.ndarray, height: np.ndarray, margin: float,
               share: float = 0.8, rim_share: float = 0.5, chroma: float = 20.0) -> bool:
    """Whether one of two bordering regions is the inside of a container whose outer wall is the other.

    Seen from above, a container's opening is closed by its near rim (the top of the outer wall) and its
    far rim (the top of the inside). So the inside is farther from the camera, borders the outer wall,
    its top is level with the outer wall's (within `margin`), its top-level points are a minority of it
    (a rim, not the top face of an object behind), at least `share` of its other points lie inside both
    the image hull of the outer wall and its own rim and the footprint hull of the two rims, and its
    hue is the outer wall's (median Lab a-b within `chroma`; two objects side by side rarely share it).

    a, b: merge_contained's region stats; pixels (P, 2) grid cells, foot (P, 2) footprint cells and
    height (P,) of all points.
    """
    inner, outer = (a, b) if a[2] > b[2] else (b, a)
    member, top, outline = inner[0], inner[4], inner[6]
    if abs(top - outer[4]) > margin or not (outline & outer[5]).any():
        return False
    if inner[7] is not None and np.linalg.norm(inner[7] - outer[7]) > chroma:
        return False
    rim = member & (height >= top - margin)
    rest = member & ~rim
    if rim.sum() > rim_share * member.sum() or not rest.any():
        return False
    outer_rim = outer[0] & (height >= outer[4] - margin)
    for coords, corners in ((pixels, outer[0] | rim), (foot, outer_rim | rim)):
        hull = np.zeros((int(coords[:, 0].max()) + 1, int(coords[:, 1].max()) + 1), np.uint8)
        cv2.fillConvexPoly(hull, cv2.convexHull(coords[corners][:, ::-1].astype(np.int32)), 1)
        if hull[coords[rest, 0], coords[rest, 1]].mean() < share:
            return False
    return True


def filled_hull(mask: np.ndarray) -> np.ndarray:
    """uint8 (h, w): 1 inside the convex hull of the true cells of mask (h, w) (zeros with fewer than 3).

    The hull of each row's leftmost and rightmost cell, which is the hull of them all (the cells between
    lie on the segment joining the two), at a fraction of cv2.convexHull's cost on every cell.
    """
    hull = np.zeros(mask.shape, np.uint8)
    if np.count_nonzero(mask) < 3:
        return hull
    rows = np.flatnonzero(mask.any(axis=1))
    left = mask.argmax(axis=1)[rows]
    right = mask.shape[1] - 1 - mask[:, ::-1].argmax(axis=1)[rows]
    corners = np.concatenate([np.stack([left, rows], 1), np.stack([right, rows], 1)]).astype(np.int32)
    cv2.fillConvexPoly(hull, cv2.convexHull(corners), 1)
    return hull


class GeometricSegmenter:
    """Weight-free segmenter: one mask per surface region standing on the table, inside the table box."""

    name = "geometric"

    def __init__(self, config: GeometricConfig | None = None, workspace: Workspace | None = None) -> None:
        self.config = config or GeometricConfig()
        self.workspace = workspace or Workspace()
        self.last_plane: np.ndarray | None = None
        self.last_upright = True
        name = self.config.merge_model.strip()
        self.merge_model = MergeModel.load(DEFAULT_MODEL if name == "default" else name) if name else None
        name = self.config.boundary_model.strip()
        self.boundary_model = BoundaryModel.load(DEFAULT_BOUNDARY_MODEL if name == "default" else name) \
            if name else None
        if self.merge_model is not None and self.merge_model.reads_boundary and self.boundary_model is None:
            raise ValueError(f"merge_model '{self.config.merge_model}' reads the boundary network's output; with "
                             "boundary_model '' use a merge model trained without it (compass-train-merge "
                             "--boundary-model '') or merge_model ''")
        # compass-train-merge sets keep_pairs: each frame then leaves (stride, region labels (h * w,) before
        # merging, adjacent pairs (M, 2), their features (M, F)) in last_pairs
        self.keep_pairs = False
        self.last_pairs: tuple[int, np.ndarray, np.ndarray, np.ndarray] | None = None
        # compass-train-boundary sets keep_inputs: each frame then leaves (stride, the boundary network's
        # input (7, h, w)) in last_inputs (None when the frame had no table or no object point)
        self.keep_inputs = False
        self.last_inputs: tuple[int, np.ndarray] | None = None

    def _foreground(self, xyz: np.ndarray, table: TableFrame, lab: np.ndarray | None = None,
                    table_lab: np.ndarray | None = None, lightness: bool = False) -> np.ndarray:
        """Boolean (...,): point xyz (..., 3) is an object point.

        It is in the camera workspace and the table box, and above the plane or (with lab (..., 3) and
        the table's median Lab) on it with another hue than the table's, or with `lightness` another
        lightness (the caller has checked that such points connect to object points).
        """
        cfg = self.config
        with np.errstate(invalid="ignore"):
            x, y = table.local(xyz)
            height = table.height(xyz)
            above = height > cfg.plane_distance
            if lab is not None and table_lab is not None:
                differs = np.zeros(height.shape, bool)
                if cfg.table_chroma > 0:
                    differs |= hue_distance(lab[..., 1:], table_lab[1:]) > cfg.table_chroma
                if lightness and cfg.table_lightness > 0:
                    differs |= np.abs(lab[..., 0] - table_lab[0]) > cfg.table_lightness
                above |= (height > -cfg.plane_distance) & differs
            return (self.workspace.contains(xyz) & above
                    & (x >= cfg.box_x_min) & (x <= cfg.box_x_max) & (y >= cfg.box_y_min) & (y <= cfg.box_y_max))

    def _with_flat_parts(self, fg: np.ndarray, grid: np.ndarray, table: TableFrame, lab: np.ndarray,
                         table_lab: np.ndarray) -> np.ndarray:
        """The foreground (h, w) and the on-plane grid points of another lightness connected to it."""
        both = self._foreground(grid, table, lab, table_lab, lightness=True)
        flat = both & ~fg
        if not flat.any():
            return fg
        _, component = cv2.connectedComponents(both.astype(np.uint8), connectivity=4)
        touching = np.unique(component[fg])
        return fg | (flat & np.isin(component, touching[touching > 0]))

    def segment(
        self, rgb: np.ndarray, depth_m: np.ndarray | None, intrinsics: Intrinsics
    ) -> list[SegmentMask]:
        """Masks (H, W) bool of the objects on the support plane; label "object", score 1.0."""
        if depth_m is None:
            raise ValueError("the geometric segmenter needs a depth image (depth source 'sensor' or "
                             "'depth_anything'); none was given")
        cfg = self.config
        height, width = depth_m.shape
        s = cfg.pixel_stride or max(1, width // 320)
        min_points = max(1, cfg.min_cluster_pixels // (s * s))
        grid = backproject_image(depth_m, intrinsics, s)  # (h, w, 3), NaN where invalid
        inside = self.workspace.contains(grid)
        self.last_plane, self.last_inputs = None, None
        if inside.sum() < 3:
            return []
        plane, self.last_upright, walls = select_support_plane(
            grid[inside], cfg.plane_distance, cfg.plane_iterations, cfg.seed, cfg.plane_max_points,
            cfg.plane_candidates, np.asarray(cfg.up_hint), cfg.max_tilt_deg)
        self.last_plane = plane
        table = table_frame(plane)
        colour = (cfg.colour_distance > 0 or cfg.crease_chroma > 0 or cfg.table_chroma > 0
                  or cfg.table_lightness > 0 or self.merge_model is not None or self.keep_pairs
                  or self.boundary_model is not None or self.keep_inputs)
        lab = grid_lab(rgb, grid.shape[:2], s) if colour else None
        table_lab = None
        if cfg.table_chroma > 0 or cfg.table_lightness > 0:
            with np.errstate(invalid="ignore"):
                on_plane = np.abs(table.height(grid)) <= cfg.plane_distance
            table_lab = np.median(lab[on_plane], axis=0) if on_plane.any() else None
        fg = self._foreground(grid, table, lab, table_lab)
        if table_lab is not None and cfg.table_lightness > 0:
            fg = self._with_flat_parts(fg, grid, table, lab, table_lab)
        with np.errstate(invalid="ignore"):
            for wall in walls:  # the other large planes in view are no objects
                fg &= ~(np.abs(grid @ wall[:3].astype(np.float32) + np.float32(wall[3])) <= 2 * cfg.plane_distance)
        if fg.sum() < min_points:
            return []
        labels = self._regions(lab, grid, fg, table, intrinsics, s, min_points)
        fg_points = grid[fg]
        point_labels = labels[fg.ravel()]
        merged = attach_overhangs(np.where(point_labels >= 0, point_labels, -1), fg_points, plane, grid[..., 2],
                                  intrinsics, s, cfg)
        labels[fg.ravel()] = merge_contained(merged, fg_points, np.argwhere(fg), table,
                                             None if lab is None else lab[fg][:, 1:],
                                             lift=max(cfg.overhang_height, cfg.plane_distance))
        low = self._keep(labels.reshape(fg.shape), grid, table, min_points, intrinsics, s)
        if lab is not None and cfg.piece_chroma > 0:
            low = join_pieces(low, grid, lab, table.height(grid), intrinsics.fx, s, cfg.piece_gap, cfg.occluded_gap,
                              cfg.piece_chroma)
        return self._full_resolution(low, rgb, depth_m, intrinsics, table, s, table_lab)

    def _regions(self, lab: np.ndarray | None, grid: np.ndarray, fg: np.ndarray, table: TableFrame,
                 intrinsics: Intrinsics, s: int, min_points: int) -> np.ndarray:
        """Flat region labels (h * w,) of the foreground grid points (-1 elsewhere)."""
        cfg = self.config
        h, w = fg.shape
        normals, normal_ok = grid_normals(np.where(fg[..., None], grid, np.nan))
        points = np.nan_to_num(grid.reshape(-1, 3))
        a, b = neighbour_pairs((h, w))
        both = fg.ravel()[a] & fg.ravel()[b]
        a, b = a[both], b[both]
        gap = cfg.cluster_eps + cfg.gap_spacings * points[a, 2] * s / intrinsics.fx  # grid spacings at its depth
        lab = lab.reshape(-1, 3) if lab is not None else None
        with np.errstate(invalid="ignore"):
            height = table.height(grid).ravel()
            flat = np.abs(height) <= cfg.plane_distance
        normals, normal_ok = np.nan_to_num(normals.reshape(-1, 3)), normal_ok.ravel()
        near, joined = edge_tests(points, normals, normal_ok, lab, a, b, gap, cfg.concave_deg, cfg.colour_distance,
                                  cfg.colour_concave_deg, cfg.crease_chroma, flat, cfg.table_chroma)
        affinity = None
        if self.boundary_model is not None or self.keep_inputs:
            inputs = boundary_inputs(lab.reshape(h, w, 3), fg, height.reshape(h, w), normals.reshape(h, w, 3),
                                     normal_ok.reshape(h, w), table.normal)
            if self.keep_inputs:
                self.last_inputs = (s, inputs)
            if self.boundary_model is not None:
                affinity = self.boundary_model.edge_probability(inputs, a, b)
                joined &= affinity >= cfg.boundary_cut
        small = max(1, cfg.absorb_pixels // (s * s))
        labels = absorb_small(region_labels(h * w, a, b, joined), fg.ravel(), small, a, b, near)
        if lab is not None and (self.merge_model is not None or self.keep_pairs):
            pairs, features = pair_features(labels, a, b, near, points, normals, normal_ok, gap, lab,
                                            np.nan_to_num(height),
                                            affinity if self.merge_model is None or self.merge_model.reads_boundary
                                            else None)
            if self.keep_pairs:
                self.last_pairs = (s, labels.copy(), pairs, features)
            if self.merge_model is not None and len(pairs):
                labels = merge_regions(labels, pairs, self.merge_model.probability(features),
                                       self.merge_model.threshold)
        if cfg.fragment_radius > 0:
            labels = join_fragments(labels, points, small, cfg.fragment_radius, min_points)
        counts = np.bincount(labels + 1)  # labels >= -1
        return np.where((counts[labels + 1] >= min_points) & (labels >= 0), labels, -1)  # noise out

    def _keep(self, labels: np.ndarray, grid: np.ndarray, table: TableFrame, min_points: int,
              intrinsics: Intrinsics, s: int) -> np.ndarray:
        """Low-resolution label image (h, w) uint16: 0 none, k + 1 the k-th kept region (largest first).

        Kept: at least min_points points, no point above box_height, and a base (its points within
        2 cm of its lowest) lying over table seen in the frame for at least half of it. A region that
        does not reach the table (lowest point above overhang_height) and comes within attach_distance
        of a region reaching above box_height, or borders it in the image, is part of that (a robot's
        hand hanging from its arm).
        """
        cfg = self.config
        ids, members = region_members(labels.ravel())
        points = grid.reshape(-1, 3)
        height = table.height(grid)
        heights = [height.reshape(-1)[m] for m in members]  # per region, as height[labels == k]
        with np.errstate(invalid="ignore"):
            tall = np.isin(labels, [k for k, hk in zip(ids, heights, strict=True) if hk.max() > cfg.box_height])
        tall_tree = cKDTree(grid[tall]) if tall.any() else None
        tall_near = (cv2.dilate(tall.astype(np.uint8), np.ones((7, 7), np.uint8)) > 0).ravel()
        table_hull = filled_hull(np.abs(height) <= cfg.plane_distance)
        kept = []
        normal = table.normal.astype(np.float32)
        reach = cfg.attach_distance
        for k, member, hk in zip(ids, members, heights, strict=True):
            if member.size < min_points:
                continue
            if hk.max() > cfg.box_height:
                continue  # reaches above the box: an arm, a person, a shelf
            if (tall_tree is not None and hk.min() > cfg.overhang_height
                    and (tall_near[member].any()
                         or tall_tree.query(points[member], k=1, distance_upper_bound=reach)[0].min() <= reach)):
                continue  # hangs from something that is not on the table
            base = points[member][hk <= hk.min() + 0.02]
            foot = base - (table.height(base))[:, None] * normal  # straight down onto the plane
            with np.errstate(invalid="ignore", divide="ignore"):
                uv = np.nan_to_num(np.round(project(foot, intrinsics) / s), nan=-1).astype(np.int64)
            u, v = uv[:, 0], uv[:, 1]
            ok = (u >= 0) & (u < labels.shape[1]) & (v >= 0) & (v < labels.shape[0])
            over = np.zeros(len(foot), bool)
            over[ok] = table_hull[v[ok], u[ok]] > 0
            if over.mean() >= 0.5:
                kept.append((int(member.size), int(k), member))
        kept.sort(key=lambda c: -c[0])
        low = np.zeros(labels.shape, np.uint16)
        for rank, (_, _, member) in enumerate(kept[: cfg.max_clusters]):
            low.reshape(-1)[member] = rank + 1  # a view: low is contiguous
        return low

    def _full_resolution(self, low: np.ndarray, rgb: np.ndarray, depth_m: np.ndarray, intrinsics: Intrinsics,
                         table: TableFrame, s: int, table_lab: np.ndarray | None) -> list[SegmentMask]:
        """Full-resolution masks of the regions of `low` (h, w).

        A pixel joins region k when its own point is foreground and its strided cell, or a neighbouring
        cell where its own is empty, belongs to k. Only the pixels of such cells are tested, each once
        (not every pixel of each region's box), with the arithmetic of a box-by-box test: a point is
        back-projected relative to its region's box corner (`_box_points`).
        """
        height, width = depth_m.shape
        n_regions = int(low.max())
        if n_regions == 0:  # every region was noise or off the table
            return []
        if s == 1:
            return [SegmentMask(low == k, "object", 1.0) for k in range(1, n_regions + 1)]
        cell_label = np.where(low > 0, low, cv2.dilate(low, np.ones((3, 3), np.uint8)))
        v, u, k = _cell_pixels(cell_label, s, height, width)
        points = _box_points(low, n_regions, s, depth_m, intrinsics, v, u, k)
        lab = None
        if table_lab is not None:  # per pixel, as cv2 converts a whole crop
            lab = cv2.cvtColor(rgb[v, u][None].astype(np.float32) / 255.0, cv2.COLOR_RGB2LAB)[0]
        fg = self._foreground(points, table, lab, table_lab, lightness=True)
        v, u, k = v[fg], u[fg], k[fg]
        order = np.argsort(k, kind="stable")
        ends = np.cumsum(np.bincount(k, minlength=n_regions + 1))
        masks = []
        for region in range(1, n_regions + 1):
            pick = order[ends[region - 1] : ends[region]]
            if pick.size:
                mask = np.zeros((height, width), dtype=bool)
                mask[v[pick], u[pick]] = True
                masks.append(SegmentMask(mask, "object", 1.0))
        return masks


def _cell_pixels(cell_label: np.ndarray, s: int, height: int, width: int) -> tuple[np.ndarray, ...]:
    """Rows (N,), columns (N,) and labels (N,) of the full-resolution pixels of the labelled cells (> 0).

    Cell (i, j) of the stride-s grid covers pixels [i s, i s + s) x [j s, j s + s), clipped to the image.
    """
    rows, cols = np.nonzero(cell_label)
    offsets = np.arange(s)
    v = (rows[:, None, None] * s + offsets[None, :, None]).repeat(s, axis=2)
    u = (cols[:, None, None] * s + offsets[None, None, :]).repeat(s, axis=1)
    k = np.broadcast_to(cell_label[rows, cols][:, None, None], v.shape)
    if (rows.max(initial=0) + 1) * s <= height and (cols.max(initial=0) + 1) * s <= width:
        return v.ravel(), u.ravel(), k.ravel()  # no cell reaches over the image's edge
    inside = (v < height) & (u < width)
    return v[inside], u[inside], k[inside]


def _box_points(low: np.ndarray, n_regions: int, s: int, depth_m: np.ndarray, intrinsics: Intrinsics,
                v: np.ndarray, u: np.ndarray, k: np.ndarray) -> np.ndarray:
    """Points (N, 3) float32 of pixels (v, u) of regions k, NaN where the depth is invalid.

    Bit for bit what `backproject_image` gives on region k's box (its cells plus one around, times s)
    with the intrinsics shifted to the box corner (v0, u0): x = ((u - u0) - (cx - u0)) z / fx in
    float32, which for a principal point off the half-pixel grid differs in the last bit from u - cx.
    """
    rows, cols = np.nonzero(low)
    labels = low[rows, cols]
    first_row = np.full(n_regions + 1, low.shape[0])  # every region 1..n_regions has a cell
    first_col = np.full(n_regions + 1, low.shape[1])
    np.minimum.at(first_row, labels, rows)
    np.minimum.at(first_col, labels, cols)
    v0 = np.maximum(0, (first_row - 1) * s)
    u0 = np.maximum(0, (first_col - 1) * s)
    cx = np.array([intrinsics.cx - c for c in u0.tolist()], np.float32)  # the box's cx, as Intrinsics holds it
    cy = np.array([intrinsics.cy - r for r in v0.tolist()], np.float32)
    z = depth_m[v, u].astype(np.float32)
    z = np.where(valid_depth(z), z, np.float32(np.nan))
    x = ((u - u0[k]).astype(np.float32) - cx[k]) * (z / np.float32(intrinsics.fx))
    y = ((v - v0[k]).astype(np.float32) - cy[k]) * (z / np.float32(intrinsics.fy))
    return np.stack([x, y, z], axis=-1)
