"""Collision checking of parallel-jaw grasps against a scene cloud (KD-tree + vectorised box tests).

The scene is split into target points (the object to grasp: it may lie between the fingers) and obstacle
points (every other object and the table: nothing of them may be inside any gripper part). Candidate
points for each oriented box come from one KD-tree ball query per box (radius = half diagonal), then an
exact vectorised point-in-box test in the box frame; there is no Python loop over points.
An optional support plane adds two analytic tests: the gripper must come from the plane's free side
(approach direction not pointing up out of the plane) and every box corner must stay above it.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from compass_grasp.gripper import GripperConfig

# Rejection codes, in the order the tests run; REASONS gives their words for status messages.
FREE, FROM_BELOW, BELOW_PLANE, FINGER_HIT, PALM_HIT, OBSTACLE_BETWEEN = range(6)
REASONS = {
    FROM_BELOW: "approach from below the support plane",
    BELOW_PLANE: "gripper would go through the support plane",
    FINGER_HIT: "finger collides with the scene",
    PALM_HIT: "palm collides with the scene",
    OBSTACLE_BETWEEN: "another object or the table lies between the fingers",
}

_CORNER_SIGNS = np.array(list(itertools.product((-1.0, 1.0), repeat=3)))  # (8, 3)


def points_in_boxes(
    tree: cKDTree,
    points: np.ndarray,
    centres: np.ndarray,
    rotations: np.ndarray,
    halves: np.ndarray,
    inflate: float = 0.0,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Points inside (inflated) oriented boxes.

    Args:
        tree: KD-tree over `points`.
        points: (P, 3) the cloud.
        centres: (B, 3) box centres in the cloud frame.
        rotations: (B, 3, 3) box axes as columns.
        halves: (B, 3) half extents along the box axes.
        inflate: the boxes are grown by this margin on every side before the test.

    Returns:
        box index (K,), point index (K,), point coordinates in the box frame (K, 3) and the distance of
        each point to the un-inflated box (K,), 0 for points inside it.
    """
    b = centres.shape[0]
    if b == 0 or points.shape[0] == 0:
        empty = np.zeros(0, dtype=np.int64)
        return empty, empty, np.zeros((0, 3)), np.zeros(0)
    radius = np.linalg.norm(halves + inflate, axis=1)
    hits = tree.query_ball_point(centres, radius, return_sorted=False)
    counts = np.fromiter((len(h) for h in hits), dtype=np.int64, count=b)
    total = int(counts.sum())
    point_idx = np.fromiter(itertools.chain.from_iterable(hits), dtype=np.int64, count=total)
    box_idx = np.repeat(np.arange(b), counts)
    local = np.einsum("kab,ka->kb", rotations[box_idx], points[point_idx] - centres[box_idx])
    excess = np.abs(local) - halves[box_idx]
    keep = np.flatnonzero(np.all(excess <= inflate, axis=1))
    box_idx, point_idx, local = box_idx[keep], point_idx[keep], local[keep]
    if inflate > 0:
        dist = np.linalg.norm(np.maximum(excess[keep], 0.0), axis=1)
    else:
        dist = np.zeros(keep.size)
    return box_idx, point_idx, local, dist


def points_in_split_boxes(
    tree: cKDTree,
    points: np.ndarray,
    centres: np.ndarray,
    rotations: np.ndarray,
    halves: np.ndarray,
    splits: tuple[int, int, int],
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Like points_in_boxes (no inflation), but each box is queried as splits[0] x splits[1] x splits[2] parts.

    Smaller balls around the parts hold far fewer points than one ball around a long box, which matters
    when the box is full of points (the closing region holds the grasped object).

    Returns:
        box index (K,), point index (K,) and coordinates in the (whole) box's frame (K, 3), each
        (box, point) pair once.
    """
    b = centres.shape[0]
    splits_arr = np.asarray(splits, dtype=int)
    grid = np.stack(np.meshgrid(*[np.arange(k) for k in splits_arr], indexing="ij"), axis=-1).reshape(-1, 3)
    parts = grid.shape[0]
    sub_half = halves / splits_arr  # (B, 3)
    offsets = -halves[:, None, :] + sub_half[:, None, :] * (2 * grid[None] + 1)  # (B, S, 3) in the box frame
    sub_centres = centres[:, None, :] + np.einsum("bij,bsj->bsi", rotations, offsets)
    owner = np.repeat(np.arange(b), parts)
    box, point, local, _ = points_in_boxes(
        tree, points, sub_centres.reshape(-1, 3), rotations[owner], np.repeat(sub_half, parts, axis=0)
    )
    parent = owner[box]
    local = local + offsets.reshape(-1, 3)[box]
    # A point on a face shared by two parts is found twice; keep it once.
    _, first = np.unique(parent * points.shape[0] + point, return_index=True)
    return parent[first], point[first], local[first]


def closing_region_points(
    tree: cKDTree,
    points: np.ndarray,
    rotations: np.ndarray,
    translations: np.ndarray,
    widths: np.ndarray,
    depths: np.ndarray,
    gripper: GripperConfig,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Points between the fingers of G grasps (the closing region), the one implementation of it.

    Args:
        tree: KD-tree over `points` (P, 3).
        points: (P, 3) cloud, usually the target object.
        rotations: (G, 3, 3) gripper axes.
        translations: (G, 3) grasp centres.
        widths: (G,) openings.
        depths: (G,) finger depths.
        gripper: finger dimensions.

    Returns:
        grasp index (K,), point index (K,) and point coordinates in the gripper frame (K, 3).
    """
    centres_local, halves = gripper.boxes(widths, depths)
    centres = translations + np.einsum("gab,gb->ga", rotations, centres_local[:, 3])
    # Queried in 2 x 2 parts along approach and closing axes: the region is full of target points,
    # and four smaller balls hold about a third fewer of them than one ball around the whole region.
    box, point, local = points_in_split_boxes(tree, points, centres, rotations, halves[:, 3], (2, 2, 1))
    return box, point, local + centres_local[box, 3]


def group_min(index: np.ndarray, values: np.ndarray, n: int, fill: float) -> np.ndarray:
    """Per-group minimum of `values` grouped by `index` in 0..n-1; `fill` where a group is empty."""
    out = np.full(n, fill, dtype=np.float64)
    np.minimum.at(out, index, values)
    return out


def group_max(index: np.ndarray, values: np.ndarray, n: int, fill: float) -> np.ndarray:
    """Per-group maximum of `values` grouped by `index` in 0..n-1; `fill` where a group is empty."""
    out = np.full(n, fill, dtype=np.float64)
    np.maximum.at(out, index, values)
    return out


def box_occupied(
    tree: cKDTree,
    points: np.ndarray,
    centres: np.ndarray,
    rotations: np.ndarray,
    half: np.ndarray,
    cell_size: float,
) -> np.ndarray:
    """Whether any point lies inside each of B oriented boxes of one size (exact, cheaper than listing points).

    Each box is cut into cells of about `cell_size`. One nearest-neighbour query per cell centre decides
    most cells: a point within the cell's inscribed sphere is inside the box, no point within its
    circumscribed sphere means the cell is empty. Only the undecided cells get an exact point-in-box test.

    Args:
        tree: KD-tree over `points`.
        points: (P, 3) the cloud.
        centres: (B, 3) box centres.
        rotations: (B, 3, 3) box axes as columns.
        half: (3,) half extents shared by all boxes.
        cell_size: target cell edge in metres.

    Returns:
        (B,) bool, True where the box contains at least one point.
    """
    b = centres.shape[0]
    hit = np.zeros(b, dtype=bool)
    if b == 0 or points.shape[0] == 0:
        return hit
    half = np.asarray(half, dtype=np.float64)
    # Near-cubic cells (no edge above the box's thinnest extent): the shell between inscribed and
    # circumscribed spheres, where cells stay undecided, is thinnest for cubes.
    cell = min(cell_size, 2 * float(half.min()))
    n = np.maximum(1, np.ceil(2 * half / cell - 1e-9)).astype(int)
    cell_half = half / n
    axes = [(-half[k] + cell_half[k] * (2 * np.arange(n[k]) + 1)) for k in range(3)]
    offsets = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)  # (C, 3) in the box frame
    cells = centres[:, None, :] + np.einsum("bij,cj->bci", rotations, offsets)  # (B, C, 3)
    r_in, r_out = float(cell_half.min()), float(np.linalg.norm(cell_half))
    dist, _ = tree.query(cells.reshape(-1, 3), k=1, distance_upper_bound=r_out * (1 + 1e-9))
    dist = dist.reshape(b, -1)
    hit = (dist <= r_in).any(axis=1)
    unsure_b, unsure_c = np.nonzero(~hit[:, None] & np.isfinite(dist) & (dist > r_in))
    if unsure_b.size:
        box, _, _, _ = points_in_boxes(
            tree, points, cells[unsure_b, unsure_c], rotations[unsure_b], np.broadcast_to(cell_half, (unsure_b.size, 3))
        )
        hit[unsure_b[np.unique(box)]] = True
    return hit


@dataclass
class CollisionReport:
    """Per-candidate outcome of `SceneModel.check` (G candidates)."""

    code: np.ndarray  # (G,) int: FREE or the first failed test
    clearance: np.ndarray  # (G,) distance of fingers (and all corners to the plane) to obstacles, capped
    # Target points between the fingers (the closing region), as flat (candidate, point) pairs with the
    # points' coordinates in the gripper frame; used for contact support and affordance at the grasp.
    between_grasp: np.ndarray  # (K,) candidate index
    between_point: np.ndarray  # (K,) index into SceneModel.target_points
    between_local: np.ndarray  # (K, 3)

    @property
    def free(self) -> np.ndarray:
        """(G,) bool: collision-free candidates."""
        return self.code == FREE

    def counts(self) -> dict[str, int]:
        """How many candidates each test rejected, by reason text (only non-zero counts)."""
        return {REASONS[c]: int(np.sum(self.code == c)) for c in REASONS if np.any(self.code == c)}


class SceneModel:
    """Target and obstacle clouds with their KD-trees, plus an optional support plane."""

    def __init__(
        self,
        target_points: np.ndarray,
        obstacle_points: np.ndarray,
        support_plane: np.ndarray | None = None,
        plane_clearance: float = 0.002,
        min_approach_elevation_deg: float = 0.0,
    ):
        """Build the trees.

        Args:
            target_points: (M, 3) points of the object to grasp.
            obstacle_points: (K, 3) everything else (other objects, table); may be empty.
            support_plane: (4,) plane (a, b, c, d) with unit normal (a, b, c) pointing to the free side,
                a*x + b*y + c*z + d = 0 on the plane; None when unknown.
            plane_clearance: box corners must stay at least this far above the plane (metres).
            min_approach_elevation_deg: the approach must descend at least this much towards the plane
                (0 allows horizontal approaches, never approaches from below).
        """
        self.target_points = np.asarray(target_points, dtype=np.float64).reshape(-1, 3)
        self.obstacle_points = np.asarray(obstacle_points, dtype=np.float64).reshape(-1, 3)
        self.target_tree = cKDTree(self.target_points)
        self.obstacle_tree = cKDTree(self.obstacle_points) if len(self.obstacle_points) else None
        if support_plane is not None:
            plane = np.asarray(support_plane, dtype=np.float64).reshape(4)
            norm = np.linalg.norm(plane[:3])
            if not np.all(np.isfinite(plane)) or norm < 1e-9:
                raise ValueError(f"support_plane must be 4 finite numbers with a non-zero normal, got {plane}")
            support_plane = plane / norm
        self.support_plane = support_plane
        self.plane_clearance = float(plane_clearance)
        self.min_approach_sin = float(np.sin(np.deg2rad(min_approach_elevation_deg)))

    def approach_allowed(self, approach: np.ndarray) -> np.ndarray:
        """(G,) bool: approach directions (G, 3) that come from the plane's free side (all True without a plane)."""
        if self.support_plane is None:
            return np.ones(approach.shape[0], dtype=bool)
        return approach @ self.support_plane[:3] <= -self.min_approach_sin + 1e-9

    def height(self, points: np.ndarray) -> np.ndarray:
        """Signed height (P,) of points (P, 3) above the support plane (+inf without a plane)."""
        if self.support_plane is None:
            return np.full(points.shape[0], np.inf)
        return points @ self.support_plane[:3] + self.support_plane[3]

    def max_depth(
        self, rotations: np.ndarray, translations: np.ndarray, widths: np.ndarray, gripper: GripperConfig
    ) -> np.ndarray:
        """(G,) deepest finger depth that keeps every gripper corner plane_clearance above the plane.

        Moving the fingers deeper shifts the whole gripper along its approach axis x, so the lowest corner
        height falls linearly with depth when x descends; +inf when there is no plane or x is horizontal.
        """
        g = rotations.shape[0]
        if self.support_plane is None or g == 0:
            return np.full(g, np.inf)
        centres_local, halves = gripper.boxes(widths, np.zeros(g))
        corner_local = centres_local[:, :3, None, :] + _CORNER_SIGNS[None, None] * halves[:, :3, None, :]
        corners = translations[:, None, None, :] + np.einsum("gab,gkcb->gkca", rotations, corner_local)
        lowest = self.height(corners.reshape(-1, 3)).reshape(g, -1).min(axis=1)
        descent = -(rotations[:, :, 0] @ self.support_plane[:3])
        with np.errstate(divide="ignore", invalid="ignore"):
            out = np.where(descent > 1e-9, (lowest - self.plane_clearance) / descent, np.inf)
        return out

    def check(
        self,
        rotations: np.ndarray,
        translations: np.ndarray,
        widths: np.ndarray,
        depths: np.ndarray,
        gripper: GripperConfig,
        clearance_ref: float = 0.01,
        cell_size: float = 0.02,
    ) -> CollisionReport:
        """Run every test on G candidate grasps.

        Args:
            rotations: (G, 3, 3) gripper axes.
            translations: (G, 3) grasp centres.
            widths: (G,) openings.
            depths: (G,) finger depths.
            gripper: the gripper's dimensions.
            clearance_ref: obstacle distance at which clearance saturates (metres).
            cell_size: cell edge of the exact occupancy test of fingers and palm (speed only, not accuracy).

        Clearance = min(distance from either finger to the nearest obstacle point, height of the lowest
        gripper corner above the support plane), capped at clearance_ref.
        """
        g = rotations.shape[0]
        code = np.full(g, FREE, dtype=np.int64)
        if g == 0:
            empty = np.zeros(0, dtype=np.int64)
            return CollisionReport(code, np.zeros(0), empty, empty, np.zeros((0, 3)))
        centres_local, halves = gripper.boxes(widths, depths)  # (G, 4, 3) each
        centres = translations[:, None, :] + np.einsum("gab,gkb->gka", rotations, centres_local)
        clearance = np.full(g, clearance_ref)

        if self.support_plane is not None:
            code[~self.approach_allowed(rotations[:, :, 0])] = FROM_BELOW
            # Corners of fingers and palm: centre + R (s * h) for the 8 sign patterns.
            corner_local = centres_local[:, :3, None, :] + _CORNER_SIGNS[None, None] * halves[:, :3, None, :]
            corners = translations[:, None, None, :] + np.einsum("gab,gkcb->gkca", rotations, corner_local)
            height = corners @ self.support_plane[:3] + self.support_plane[3]  # (G, 3, 8)
            lowest = height.reshape(g, -1).min(axis=1)
            code[(code == FREE) & (lowest < self.plane_clearance)] = BELOW_PLANE
            clearance = np.minimum(clearance, np.maximum(lowest, 0.0))

        # Fingers and palm against everything: the target's own surface may not be inside them either.
        trees = [(self.target_tree, self.target_points)]
        if self.obstacle_tree is not None:
            trees.append((self.obstacle_tree, self.obstacle_points))
        for part, part_code in ((0, FINGER_HIT), (1, FINGER_HIT), (2, PALM_HIT)):
            for tree, pts in trees:
                live = np.flatnonzero(code == FREE)
                if live.size == 0:
                    break
                hit = box_occupied(tree, pts, centres[live, part], rotations[live], halves[0, part], cell_size)
                code[live[hit]] = part_code

        # Nothing but the target may sit between the fingers (the hand would squeeze it too).
        live = np.flatnonzero(code == FREE)
        if live.size and self.obstacle_tree is not None:
            box, _, _, _ = points_in_boxes(
                self.obstacle_tree, self.obstacle_points, centres[live, 3], rotations[live], halves[live, 3]
            )
            code[live[np.unique(box)]] = OBSTACLE_BETWEEN

        live = np.flatnonzero(code == FREE)
        if live.size and self.obstacle_tree is not None:
            # Clearance of the fingers (the parts that pass closest to neighbours); the palm's distance to
            # the table is already in `clearance` through the lowest corner.
            for part in (0, 1):
                box, _, _, dist = points_in_boxes(
                    self.obstacle_tree,
                    self.obstacle_points,
                    centres[live, part],
                    rotations[live],
                    halves[live, part],
                    inflate=clearance_ref,
                )
                clearance[live] = np.minimum(clearance[live], group_min(box, dist, live.size, clearance_ref))
        box, point, local = closing_region_points(
            self.target_tree,
            self.target_points,
            rotations[live],
            translations[live],
            widths[live],
            depths[live],
            gripper,
        )
        box = live[box]
        return CollisionReport(
            code=code,
            clearance=np.clip(clearance, 0.0, clearance_ref),
            between_grasp=box,
            between_point=point,
            between_local=local,
        )


def widest_free_opening(
    scene: SceneModel,
    rotation: np.ndarray,
    translation: np.ndarray,
    width: float,
    depth: float,
    gripper: GripperConfig,
    step: float = 0.01,
) -> float:
    """The widest pre-grasp opening, from `width` up to gripper.max_width, at which one grasp is still free.

    A hand approaches with its fingers apart by more than the planned opening, so that an object a little
    wider than seen does not meet a finger on the way in; how much more is bounded by what the scene allows
    (fingers reaching into the table under a tilted grasp, or into a neighbour). Openings are tried from the
    widest down in `step`s; `width` itself when no wider one is free.

    Args:
        scene: the collision model the grasp was planned in.
        rotation: (3, 3) gripper axes.
        translation: (3,) grasp centre.
        width: the planned opening.
        depth: the finger depth.
        gripper: the gripper's dimensions.
        step: spacing of the openings tried (metres).
    """
    if step <= 0:
        raise ValueError(f"step must be > 0, got {step}")
    wider = np.arange(gripper.max_width, width, -step)
    wider = wider[wider > width]
    if wider.size == 0:
        return float(width)
    n = wider.size
    report = scene.check(np.repeat(rotation[None], n, axis=0), np.repeat(translation[None], n, axis=0), wider,
                         np.full(n, depth), gripper)
    free = np.flatnonzero(report.free)
    return float(wider[free[0]]) if free.size else float(width)
