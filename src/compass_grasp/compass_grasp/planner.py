"""plan_grasps: from an affordance cloud (and a scene cloud) to a ranked grasp decision with a status.

Statuses: "ok" (grasps[best] is the choice), "no_target" (the model abstained: target_instance < 0, the
target has no points, or its affordance is all below `min_affordance`), "no_grasp" (a target exists but no
collision-free grasp holds any of its affordance). Each comes with a human-readable reason. Malformed
inputs (wrong shapes, affordance outside [0, 1]) raise ValueError; non-finite rows are dropped and counted.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
from compass_common.plane_fit import in_plane_axes, ransac_plane
from scipy.spatial import cKDTree

from compass_grasp.antipodal import AntipodalConfig
from compass_grasp.anygrasp_backend import AnyGraspConfig
from compass_grasp.backends import FACTORIES, GraspBackend
from compass_grasp.collision import SceneModel
from compass_grasp.completion import extrude_to_plane
from compass_grasp.grasp_set import GraspSet
from compass_grasp.gripper import GripperConfig
from compass_grasp.ranking import affordance_at_grasps, rank_grasps

BACKENDS = tuple(FACTORIES)
STATUSES = ("ok", "no_target", "no_grasp")


@dataclass(frozen=True)
class GraspConfig:
    """Everything plan_grasps needs besides the clouds.

    backend: "antipodal" (default, no weights) or "anygrasp" (licensed SDK, see anygrasp_backend).
    min_affordance: the target's largest affordance must reach this, else the status is no_target.
    min_grasp_affordance: grasps whose affordance at the grasp is not above this are dropped.
    confidence_exponent: grasps rank by confidence ** this x affordance at the grasp (1: the paper's rule).
    nms_translation, nms_rotation_deg: duplicates closer than both thresholds are suppressed.
    max_grasps: at most this many grasps are returned (best first).
    min_target_points: fewer target points than this -> no_grasp (too little to fit contacts).
    support_plane: known table plane (a, b, c, d), normal towards the free side, in the cloud's frame.
    estimate_support_plane: fit the plane (RANSAC) to the scene points outside the objects when not given.
    plane_distance_threshold, plane_min_inlier_fraction: RANSAC inlier distance and required share.
    plane_clearance: gripper box corners must stay this far above the plane (metres).
    min_approach_elevation_deg: approaches must descend at least this angle towards the plane.
    scene_merge_radius: scene points this close to an object point belong to that object (metres).
    complete_to_plane: for single camera views: add walls of points along the target's footprint boundary
        down to the support plane (completion.extrude_to_plane) before sampling, so that hidden far faces
        exist; needs a support plane; antipodal backend only. The new points carry the affordance of
        the seen point they extend.
    completion_spacing: cell size and wall point spacing of that completion (metres).
    completion_pair_depth: walls deeper than this under the highest seen point of their cell pair only
        with points the camera saw (under an overhang walls may stand where there is nothing; metres).
        With the camera known (antipodal.normal_orientation "camera"), walls the camera saw past are
        left out first.
    """

    backend: str = "antipodal"
    gripper: GripperConfig = field(default_factory=GripperConfig)
    antipodal: AntipodalConfig = field(default_factory=AntipodalConfig)
    anygrasp: AnyGraspConfig = field(default_factory=AnyGraspConfig)
    min_affordance: float = 0.05
    min_grasp_affordance: float = 0.0
    confidence_exponent: float = 1.0
    nms_translation: float = 0.01
    nms_rotation_deg: float = 20.0
    max_grasps: int = 50
    min_target_points: int = 10
    support_plane: tuple[float, float, float, float] | None = None
    estimate_support_plane: bool = True
    plane_distance_threshold: float = 0.005
    plane_min_inlier_fraction: float = 0.3
    plane_clearance: float = 0.002
    min_approach_elevation_deg: float = 0.0
    scene_merge_radius: float = 0.004
    complete_to_plane: bool = False
    completion_spacing: float = 0.004
    completion_pair_depth: float = 0.015

    def __post_init__(self) -> None:
        if self.backend not in BACKENDS:
            raise ValueError(f"GraspConfig.backend must be one of {BACKENDS}, got {self.backend!r}")
        for name in ("min_affordance", "min_grasp_affordance"):
            if not 0 <= getattr(self, name) < 1:
                raise ValueError(f"GraspConfig.{name} must be in [0, 1), got {getattr(self, name)}")
        if not 0 < self.confidence_exponent <= 10:
            raise ValueError(f"GraspConfig.confidence_exponent must be in (0, 10], got {self.confidence_exponent}")
        if self.nms_translation < 0 or not 0 <= self.nms_rotation_deg <= 180:
            raise ValueError("GraspConfig.nms_translation must be >= 0 and nms_rotation_deg in [0, 180]")
        if self.max_grasps < 1 or self.min_target_points < 2:
            raise ValueError("GraspConfig.max_grasps must be >= 1 and min_target_points >= 2")
        if self.support_plane is not None:
            plane = np.asarray(self.support_plane, dtype=np.float64)
            if plane.shape != (4,) or not np.isfinite(plane).all() or np.linalg.norm(plane[:3]) < 1e-9:
                raise ValueError(
                    f"GraspConfig.support_plane must be (a, b, c, d) with a non-zero normal, got {self.support_plane}"
                )
        if self.plane_distance_threshold <= 0 or not 0 < self.plane_min_inlier_fraction <= 1:
            raise ValueError("GraspConfig.plane_distance_threshold must be > 0, plane_min_inlier_fraction in (0, 1]")
        if self.completion_spacing <= 0:
            raise ValueError(f"GraspConfig.completion_spacing must be > 0, got {self.completion_spacing}")
        if not self.completion_pair_depth >= 0:
            raise ValueError(f"GraspConfig.completion_pair_depth must be >= 0, got {self.completion_pair_depth}")
        if self.plane_clearance < 0 or self.scene_merge_radius < 0:
            raise ValueError("GraspConfig.plane_clearance and scene_merge_radius must be >= 0")
        if not 0 <= self.min_approach_elevation_deg < 90:
            raise ValueError(
                f"GraspConfig.min_approach_elevation_deg must be in [0, 90), got {self.min_approach_elevation_deg}"
            )


@dataclass
class GraspDecision:
    """Result of plan_grasps; `grasps` sorted by score, `best` = 0 when status is "ok", else None."""

    status: str
    reason: str
    grasps: GraspSet
    best: int | None
    target_instance: int = -1
    support_plane: np.ndarray | None = None
    stats: dict = field(default_factory=dict)
    completion: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))  # (K, 3) walls complete_to_plane added

    @property
    def best_grasp(self) -> GraspSet | None:
        """The chosen grasp as a one-element set, or None."""
        return None if self.best is None else self.grasps[self.best]


def make_backend(config: GraspConfig) -> GraspBackend:
    """The candidate generator named by config.backend (AnyGraspUnavailable when the SDK is missing)."""
    return FACTORIES[config.backend](config)


def estimate_plane(points: np.ndarray, toward: np.ndarray, config: GraspConfig) -> np.ndarray | None:
    """RANSAC plane (a, b, c, d) of `points` (S, 3) with the normal turned towards `toward` (3,), or None.

    None when there are too few points or the inliers are fewer than plane_min_inlier_fraction of them.
    """
    if points.shape[0] < 50:
        return None
    # (compass_common.plane_fit: the same plane on every run, which open3d's threaded RANSAC is not)
    plane, inliers = ransac_plane(points, config.plane_distance_threshold, 200, config.antipodal.seed)
    if inliers.sum() < config.plane_min_inlier_fraction * points.shape[0]:
        return None
    if plane[:3] @ toward + plane[3] < 0:
        plane = -plane
    return plane


def no_pair_reason(funnel: dict[str, int], config: GraspConfig, has_plane: bool) -> str:
    """The no-contact-pair message, with how many anchors kept a partner through each test (the pair funnel).

    The first count that drops to 0 names the cause: nothing thin enough for the opening, no opposed
    surfaces, or (with a support plane) contacts too low for the finger tips.
    """
    if not funnel.get("anchors"):
        return "no antipodal contact pair found: no target point has a usable surface normal"
    text = (f"no antipodal contact pair found: of {funnel['anchors']} anchor points {funnel['within_width']} have "
            f"a point within the gripper's {100 * config.gripper.max_contact_width:.1f} cm contact width, "
            f"{funnel['antipodal']} an opposed one inside the friction cones")
    if has_plane:
        low = config.plane_clearance + config.antipodal.min_depth
        text += f", {funnel['above_plane']} with both contacts at least {1000 * low:.0f} mm above the support plane"
    return text


def narrowest_extent(points: np.ndarray, up: np.ndarray, directions: int = 36) -> float:
    """Narrowest width (m) of points (N, 3) across any direction perpendicular to `up` (2nd-98th percentile)."""
    a, b = in_plane_axes(up / np.linalg.norm(up))
    ang = np.linspace(0, np.pi, directions, endpoint=False)
    proj = points @ (np.outer(np.cos(ang), a) + np.outer(np.sin(ang), b)).T  # (N, directions)
    lo, hi = np.percentile(proj, [2, 98], axis=0)
    return float((hi - lo).min())


def too_wide_note(target_pts: np.ndarray, plane: np.ndarray | None, config: GraspConfig) -> str:
    """'; ... wider than the hand' when the target (no contact pair found) is wider than the opening every way."""
    if plane is None or len(target_pts) < 10:
        return ""
    width = narrowest_extent(target_pts, plane[:3])
    if width <= config.gripper.max_contact_width:
        return ""
    return (f"; the object is {100 * width:.1f} cm across at its narrowest horizontal extent seen, wider than the "
            f"gripper's {100 * config.gripper.max_contact_width:.1f} cm contact width (gripper.max_width less "
            f"gripper.width_margin): this hand cannot close around it")


def _decision(status: str, reason: str, target: int, **stats) -> GraspDecision:
    return GraspDecision(
        status=status, reason=reason, grasps=GraspSet.empty(), best=None, target_instance=target, stats=stats
    )


def _as_array(name: str, value, shape_tail: tuple[int, ...], dtype) -> np.ndarray:
    arr = np.asarray(value, dtype=dtype)
    if arr.ndim != 1 + len(shape_tail) or arr.shape[1:] != shape_tail:
        want = "(N, " + ", ".join(map(str, shape_tail)) + ")" if shape_tail else "(N,)"
        raise ValueError(f"{name} must have shape {want}, got {arr.shape}")
    return arr


def plan_grasps(
    points: np.ndarray,
    affordance: np.ndarray,
    instance: np.ndarray,
    target_instance: int,
    scene_points: np.ndarray | None = None,
    config: GraspConfig | None = None,
    *,
    backend: GraspBackend | None = None,
    colors: np.ndarray | None = None,
) -> GraspDecision:
    """Grasp candidates on the target instance, ranked by confidence x affordance at the grasp.

    Args:
        points: (N, 3) points of all segmented objects (metres, any frame, e.g. the camera's).
        affordance: (N,) per-point affordance in [0, 1] for the intent.
        instance: (N,) instance id per point.
        target_instance: the instance the intent selects; < 0 when the model abstained.
        scene_points: (S, 3) whole-scene cloud (objects and table) for collisions, or None.
        config: settings; GraspConfig() when None.
        backend: a prebuilt backend (make_backend(config)) to reuse loaded models; built when None.
        colors: (N, 3) colours of `points`, handed to the backend (the AnyGrasp SDK uses them).

    Returns:
        GraspDecision with status "ok" | "no_target" | "no_grasp" and a reason.
    """
    config = config or GraspConfig()
    started = time.perf_counter()
    target = int(target_instance)
    pts = _as_array("points", points, (3,), np.float64)
    n = pts.shape[0]
    aff = np.asarray(affordance, dtype=np.float64).reshape(-1) if np.ndim(affordance) else None
    if aff is None or aff.shape != (n,):
        raise ValueError(f"affordance must have shape ({n},) to match points, got {np.shape(affordance)}")
    inst = np.asarray(instance)
    if inst.shape != (n,):
        raise ValueError(f"instance must have shape ({n},) to match points, got {inst.shape}")
    if n and not np.issubdtype(inst.dtype, np.integer):
        if not np.all(np.isfinite(inst)) or np.any(inst != np.round(inst)):
            raise ValueError("instance ids must be integers")
        inst = inst.astype(np.int64)
    finite = np.isfinite(pts).all(axis=1) & np.isfinite(aff)
    dropped = int(n - finite.sum())
    if np.any((aff[finite] < -1e-6) | (aff[finite] > 1 + 1e-6)):
        raise ValueError(
            f"affordance must lie in [0, 1], got values in [{aff[finite].min():.3g}, {aff[finite].max():.3g}]"
        )
    pts, aff, inst = pts[finite], np.clip(aff[finite], 0.0, 1.0), inst[finite].astype(np.int64)
    note = f" ({dropped} non-finite points dropped)" if dropped else ""
    col = None
    if colors is not None:
        col = _as_array("colors", colors, (3,), np.asarray(colors).dtype)
        if col.shape[0] != n:
            raise ValueError(f"colors must have shape ({n}, 3) to match points, got {col.shape}")
        col = col[finite]

    if pts.shape[0] == 0:
        what = f"all {n} points are non-finite" if n else "the affordance cloud is empty"
        return _decision("no_target", f"no target: {what}", -1, dropped=dropped)
    if target < 0:
        return _decision(
            "no_target", f"no target: the model abstained (target_instance = {target}){note}", target, dropped=dropped
        )
    on_target = inst == target
    if not on_target.any():
        present = ", ".join(str(i) for i in np.unique(inst)[:20])
        return _decision(
            "no_target",
            f"no target: instance {target} has no points (instances present: {present}){note}",
            target,
            dropped=dropped,
        )
    peak = float(aff[on_target].max())
    if peak < config.min_affordance:
        return _decision(
            "no_target",
            f"no target: max affordance on instance {target} is {peak:.3f} < "
            f"min_affordance {config.min_affordance:.3f} (the model abstains){note}",
            target,
            dropped=dropped,
        )
    target_pts, target_aff = pts[on_target], aff[on_target]
    if target_pts.shape[0] < config.min_target_points:
        return _decision(
            "no_grasp",
            f"no grasp: instance {target} has only {target_pts.shape[0]} points "
            f"(< min_target_points {config.min_target_points}){note}",
            target,
            dropped=dropped,
        )

    # Obstacles: the other objects, plus scene points that are not part of any object (table, clutter).
    obstacles = [pts[~on_target]]
    leftover = np.zeros((0, 3))
    if scene_points is not None:
        scene = _as_array("scene_points", scene_points, (3,), np.float64)
        scene = scene[np.isfinite(scene).all(axis=1)]
        if scene.shape[0]:
            dist, _ = cKDTree(pts).query(scene, k=1, distance_upper_bound=max(config.scene_merge_radius, 1e-9))
            leftover = scene[~np.isfinite(dist)]
            obstacles.append(leftover)
    obstacle_pts = np.concatenate(obstacles)
    centroid = target_pts.mean(axis=0)
    plane = None
    if config.support_plane is not None:
        plane = np.asarray(config.support_plane, dtype=np.float64)
        plane = plane / np.linalg.norm(plane[:3])
    elif config.estimate_support_plane:
        plane = estimate_plane(leftover, centroid, config)
    backend = backend if backend is not None else make_backend(config)
    known_normals, lone, wall_points = None, None, np.zeros((0, 3))
    if config.complete_to_plane and plane is not None and backend.uses_completion:
        camera = None
        if config.antipodal.normal_orientation == "camera":  # a single view: carve what the camera saw through
            camera = np.asarray(config.antipodal.camera_position, dtype=np.float64)
        walls = extrude_to_plane(target_pts, plane, config.completion_spacing, camera,
                                 np.concatenate([target_pts, obstacle_pts]))
        known_normals = np.concatenate([np.full_like(target_pts, np.nan), walls.normals])
        lone = np.concatenate([np.zeros(len(target_pts), bool), walls.depth > config.completion_pair_depth])
        target_pts = np.concatenate([target_pts, walls.points])
        target_aff = np.concatenate([target_aff, target_aff[walls.source]])
        wall_points = walls.points
    scene_model = SceneModel(target_pts, obstacle_pts, plane, config.plane_clearance, config.min_approach_elevation_deg)

    scene_colors = None
    if col is not None:  # colours of the model's target points (walls: their seen point's), then obstacles
        target_col = col[on_target]
        if len(wall_points):
            target_col = np.concatenate([target_col, target_col[walls.source]])
        scene_colors = np.concatenate(
            [target_col, col[~on_target], np.full((len(leftover), 3), 128, dtype=col.dtype)]
        )
    grasps, sampler_stats = backend.sample(target_pts, scene_model, target_aff, target, known_normals=known_normals,
                                           lone=lone, colors=scene_colors)
    stats = {
        "dropped": dropped,
        "target_points": int(target_pts.shape[0]),
        "obstacle_points": int(len(obstacle_pts)),
        "support_plane": plane is not None,
        "completed_points": len(wall_points),
        **sampler_stats,
    }

    if len(grasps) == 0:
        rejected = sampler_stats.get("rejected") or {}
        funnel = sampler_stats.get("pair_funnel") or {}
        detail = ", ".join(f"{v} {k}" for k, v in rejected.items()) or no_pair_reason(funnel, config, plane is not None)
        if not rejected and funnel.get("anchors"):
            detail += too_wide_note(target_pts, plane, config)
        tried = sampler_stats.get("candidates", sampler_stats.get("sdk_grasps", 0))
        return GraspDecision(
            "no_grasp",
            f"no grasp: none of {tried} candidates on instance {target} is collision-free ({detail}){note}",
            GraspSet.empty(),
            None,
            target,
            plane,
            stats,
            wall_points,
        )

    if backend.measures_affordance:
        at_grasp = grasps.affordances
    else:
        at_grasp, _ = affordance_at_grasps(grasps, target_pts, target_aff, config.gripper, scene_model.target_tree)
    keep = at_grasp > config.min_grasp_affordance
    if not keep.any():
        return GraspDecision(
            "no_grasp",
            f"no grasp: {len(grasps)} collision-free grasps on instance {target}, but "
            f"none holds affordance > {config.min_grasp_affordance:.3f} between the fingers "
            f"(peak affordance {peak:.3f}){note}",
            GraspSet.empty(),
            None,
            target,
            plane,
            stats,
            wall_points,
        )
    ranked = rank_grasps(grasps[np.flatnonzero(keep)], at_grasp[keep], config.confidence_exponent)
    ranked = ranked.nms(config.nms_translation, config.nms_rotation_deg)[: config.max_grasps]
    stats["returned"] = len(ranked)
    stats["seconds"] = time.perf_counter() - started
    top = ranked[0]
    spread = (" (anchors spread over the whole object: the affordance-biased round had no free grasp)"
              if "biased_round" in stats else "")
    reason = (
        f"ok: best of {len(ranked)} grasps on instance {target}: score {top.scores[0]:.3f} = confidence "
        f"{top.grasp_scores[0]:.3f} x affordance {top.affordances[0]:.3f}, width {top.widths[0] * 100:.1f} cm"
        f"{spread}{note}"
    )
    return GraspDecision("ok", reason, ranked, 0, target, plane, stats, wall_points)


__all__ = ["BACKENDS", "STATUSES", "GraspBackend", "GraspConfig", "GraspDecision", "estimate_plane", "make_backend",
           "plan_grasps"]
