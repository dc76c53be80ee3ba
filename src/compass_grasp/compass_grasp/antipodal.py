"""Antipodal grasp sampler, the default backend: needs no weights, only the target cloud and the scene.

Steps (all vectorised over points and candidates):
1. Normals of the target cloud with open3d, oriented towards the camera (partial views) or away from the
   object's centroid (full clouds). For "centroid" the side is decided locally first: away from the mean
   of the point's orient_k nearest neighbours when that offset is clear (more than orient_tau), which gets
   thin walls, handles and blades right (the global centroid would turn a mug's inner wall outwards), and
   away from the object's centroid where the neighbourhood is flat.
2. Anchor points drawn at random (optionally biased towards high affordance); for each anchor the partner
   contact is drawn among the target points that make the pair antipodal: the line between the contacts
   lies inside both friction cones (half-angle atan(mu)) and the contact distance fits the gripper.
3. Several approach directions per pair, perpendicular to the closing axis (spread over the half circle
   facing the support plane when one is known), each at several finger depths.
4. Collision check of fingers and palm against the whole scene (collision.SceneModel).
5. Grasp confidence in [0, 1]: w_a * antipodality + w_s * contact support + w_c * clearance + w_m * centring,
   where antipodality = how far inside the friction cones the pair is, contact support = how much of the
   finger pads the target covers (extent of the target points between the fingers along x and z, relative
   to the pad), clearance = distance from fingers and palm to the nearest obstacle, saturating at
   clearance_ref, and centring = 1 - (distance from the grasp centre to the target's centroid) / (the
   target's radius): a grasp far from the centre of mass must resist the object's weight as a torque.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import open3d as o3d
from scipy.spatial import cKDTree

from compass_grasp.collision import FREE, SceneModel, group_max, group_min
from compass_grasp.grasp_set import GraspSet
from compass_grasp.gripper import GripperConfig
from compass_grasp.rim import RimConfig, rim_candidates

NORMAL_ORIENTATIONS = ("centroid", "camera")
MIN_NORMAL_NEIGHBOURS = 5


@dataclass(frozen=True)
class AntipodalConfig:
    """Settings of the antipodal sampler.

    Sampling:
        num_candidates: grasp poses generated and checked (pairs x approaches x depths).
        approaches_per_pair: approach directions per contact pair.
        depths: finger depths past the grasp centre tried for every approach (metres).
        min_depth: near the support plane a depth is reduced to what the plane allows, but not below this.
        friction_coef: Coulomb friction coefficient mu; the friction cone half-angle is atan(mu).
        anchor_oversampling: at most this many anchors per needed pair; anchors are tried in rounds of
            2 per needed pair until enough pairs are found (many anchors have no antipodal partner).
        affordance_bias: share of anchors drawn in proportion to affordance (0 = uniform).
        seed: random seed; the same inputs and seed give the same grasps.
    Normals:
        normal_radius, normal_max_nn: open3d hybrid neighbourhood for normal estimation.
        normal_orientation: "centroid" (away from the object's centre) or "camera" (towards camera_position).
        orient_k, orient_tau: neighbourhood size and offset threshold (metres) of the local orientation.
        camera_position: camera centre in the cloud's frame (the origin for camera-frame clouds).
    Confidence:
        weight_antipodal, weight_support, weight_clearance, weight_centre: non-negative, summing to 1.
        clearance_ref: obstacle distance (metres) at which the clearance term reaches 1.
    Dishes:
        rim_grasps: when no antipodal candidate is collision-free, fall back to rim pinches on a dish (rim.py:
            a plate's lip, which no antipodal pair holds); their antipodality term is how upright the lip's
            inner wall stands.
        rim_max_wall_tilt_deg: a rim pinch needs the lip's inner wall to lean at most this far from the
            vertical (90: any).
        rim_hand_tilt_deg: a rim pinch turns about the lip's tangent by this angle, closing outwards and
            down, so that the outer finger comes in under the lip (0: straight down the plane's normal).
    """

    num_candidates: int = 500
    approaches_per_pair: int = 8
    depths: tuple[float, ...] = (0.01, 0.02)
    min_depth: float = 0.003
    friction_coef: float = 0.5
    anchor_oversampling: float = 8.0
    affordance_bias: float = 0.8
    seed: int = 0
    normal_radius: float = 0.02
    normal_max_nn: int = 20
    normal_orientation: str = "centroid"
    orient_k: int = 24
    orient_tau: float = 0.0003
    camera_position: tuple[float, float, float] = (0.0, 0.0, 0.0)
    weight_antipodal: float = 0.5
    weight_support: float = 0.3
    weight_clearance: float = 0.2
    weight_centre: float = 0.0
    clearance_ref: float = 0.01
    rim_grasps: bool = True
    rim_max_wall_tilt_deg: float = 45.0
    rim_hand_tilt_deg: float = 25.0

    def __post_init__(self) -> None:
        if self.num_candidates < 1:
            raise ValueError(f"AntipodalConfig.num_candidates must be >= 1, got {self.num_candidates}")
        if self.approaches_per_pair < 1:
            raise ValueError(f"AntipodalConfig.approaches_per_pair must be >= 1, got {self.approaches_per_pair}")
        depths = tuple(float(d) for d in self.depths)
        if not depths or any(not math.isfinite(d) or d < 0 for d in depths):
            raise ValueError(f"AntipodalConfig.depths must be a non-empty list of values >= 0, got {self.depths}")
        object.__setattr__(self, "depths", depths)
        if not 0 <= self.min_depth <= min(depths):
            raise ValueError(f"AntipodalConfig.min_depth must be in [0, min(depths)], got {self.min_depth}")
        if not (math.isfinite(self.friction_coef) and self.friction_coef > 0):
            raise ValueError(f"AntipodalConfig.friction_coef must be > 0, got {self.friction_coef}")
        if self.anchor_oversampling < 1:
            raise ValueError(f"AntipodalConfig.anchor_oversampling must be >= 1, got {self.anchor_oversampling}")
        if not 0 <= self.affordance_bias <= 1:
            raise ValueError(f"AntipodalConfig.affordance_bias must be in [0, 1], got {self.affordance_bias}")
        if self.normal_radius <= 0 or self.normal_max_nn < 3:
            raise ValueError("AntipodalConfig.normal_radius must be > 0 and normal_max_nn >= 3")
        if self.orient_k < 3 or self.orient_tau < 0:
            raise ValueError("AntipodalConfig.orient_k must be >= 3 and orient_tau >= 0")
        if self.normal_orientation not in NORMAL_ORIENTATIONS:
            raise ValueError(
                f"AntipodalConfig.normal_orientation must be one of {NORMAL_ORIENTATIONS}, "
                f"got {self.normal_orientation!r}"
            )
        if len(self.camera_position) != 3 or not all(math.isfinite(v) for v in self.camera_position):
            raise ValueError(f"AntipodalConfig.camera_position must be 3 finite numbers, got {self.camera_position}")
        weights = (self.weight_antipodal, self.weight_support, self.weight_clearance, self.weight_centre)
        if min(weights) < 0 or abs(sum(weights) - 1) > 1e-6:
            raise ValueError(f"AntipodalConfig weights must be >= 0 and sum to 1, got {weights}")
        if self.clearance_ref <= 0:
            raise ValueError(f"AntipodalConfig.clearance_ref must be > 0, got {self.clearance_ref}")
        if not 0 < self.rim_max_wall_tilt_deg <= 90:
            raise ValueError("AntipodalConfig.rim_max_wall_tilt_deg must be in (0, 90], "
                             f"got {self.rim_max_wall_tilt_deg}")
        if not 0 <= self.rim_hand_tilt_deg < 90:
            raise ValueError(f"AntipodalConfig.rim_hand_tilt_deg must be in [0, 90), got {self.rim_hand_tilt_deg}")


@dataclass
class SamplerStats:
    """What the sampler did, for status messages and benchmarks."""

    anchors: int = 0
    antipodal_pairs: int = 0
    rim_candidates: int = 0
    candidates: int = 0
    collision_free: int = 0
    rejected: dict[str, int] = field(default_factory=dict)
    # Anchors tried, and how many of them kept a partner through each test of the pair search in turn:
    # within the gripper's contact width, then inside the friction cones, then high enough above the
    # support plane for the finger tips (what a "no contact pair" message reports).
    pair_funnel: dict[str, int] = field(default_factory=dict)


def estimate_normals(points: np.ndarray, config: AntipodalConfig, tree: cKDTree | None = None) -> np.ndarray:
    """Unit normals (M, 3) of a cloud (M, 3) with open3d, oriented as `config.normal_orientation` says.

    A point with fewer than MIN_NORMAL_NEIGHBOURS points (itself included) within normal_radius gets NaN:
    open3d falls back to an arbitrary axis there, which made false antipodal pairs on sparse clouds; a
    NaN normal fails every friction-cone test, so the point takes part in no pair. `tree` (a KD-tree
    over `points`) is reused when given.
    """
    pcd = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(np.asarray(points, dtype=np.float64)))
    pcd.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(radius=config.normal_radius, max_nn=config.normal_max_nn))
    normals = np.asarray(pcd.normals).copy()
    k = min(max(config.orient_k, MIN_NORMAL_NEIGHBOURS), points.shape[0])
    dist, idx = (tree if tree is not None else cKDTree(points)).query(points, k=k)
    dist, idx = dist.reshape(len(points), -1), idx.reshape(len(points), -1)
    if config.normal_orientation == "camera":
        side = np.einsum("ij,ij->i", normals, np.asarray(config.camera_position, dtype=np.float64) - points)
    else:
        side = np.einsum("ij,ij->i", normals, points - points.mean(axis=0))
        local = np.einsum("ij,ij->i", normals, points - points[idx[:, : config.orient_k]].mean(axis=1))
        side = np.where(np.abs(local) > config.orient_tau, local, side)
    normals[side < 0] *= -1
    sparse = np.count_nonzero(dist <= config.normal_radius, axis=1) < MIN_NORMAL_NEIGHBOURS
    normals[sparse] = np.nan
    return normals


def perpendicular(axis: np.ndarray) -> np.ndarray:
    """Unit vectors (P, 3) perpendicular to unit vectors `axis` (P, 3)."""
    helper = np.where(np.abs(axis[:, :1]) < 0.9, np.array([[1.0, 0.0, 0.0]]), np.array([[0.0, 1.0, 0.0]]))
    perp = np.cross(axis, helper)
    return perp / np.linalg.norm(perp, axis=1, keepdims=True)


class AntipodalSampler:
    """Samples, checks and scores antipodal grasps on one target object."""

    def __init__(self, config: AntipodalConfig | None = None, gripper: GripperConfig | None = None):
        self.config = config or AntipodalConfig()
        self.gripper = gripper or GripperConfig()

    def _pairs(
        self,
        points: np.ndarray,
        normals: np.ndarray,
        affordance: np.ndarray | None,
        scene: SceneModel,
        rng: np.random.Generator,
        known: np.ndarray | None = None,
        lone: np.ndarray | None = None,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, dict[str, int]]:
        """Antipodal contact pairs: indices i (P,), j (P,), antipodality in [0, 1] (P,), the pair funnel.

        When either contact has a known normal (`known`, (M,) bool: completion walls), the closing line
        must lie within half the friction cone's angle at both: a wall stands for a hidden face only to
        within a cell, and a finger pad that meets the face at a slant swings its far end (finger_width / 2
        away) into the face by that much times the sine of the slant, where the sparse wall may not show it.
        `lone` ((M,) bool, walls deep under their column's seen top) marks walls that pair only with a seen
        point: under an overhang (a spout, a flared rim) walls stand where there is no material, and a
        contact the camera saw keeps the grasp on the object; near the top (and on low objects) two walls
        may pair.

        Pairs whose fingers would have to reach below the support plane (the outer side of a contact,
        min_depth further down, lies under it, e.g. closing vertically on an object resting on the table,
        or closing on a part lower than min_depth) are dropped here, because no approach direction can fix
        them.
        """
        cfg, grip = self.config, self.gripper
        m = points.shape[0]
        per_pair = cfg.approaches_per_pair * len(cfg.depths)
        n_pairs = max(1, math.ceil(cfg.num_candidates / per_pair))
        n_anchor = min(m, math.ceil(n_pairs * cfg.anchor_oversampling))
        chunk = max(32, 2 * n_pairs)
        weights = np.full(m, 1.0 / m)
        if affordance is not None and cfg.affordance_bias > 0 and float(affordance.sum()) > 0:
            weights = (1 - cfg.affordance_bias) * weights + cfg.affordance_bias * affordance / affordance.sum()
        weights[np.isnan(normals[:, 0])] = 0.0  # no normal, no pair
        n_anchor = min(n_anchor, int(np.count_nonzero(weights)))
        funnel = dict.fromkeys(("anchors", "within_width", "antipodal", "above_plane"), 0)
        if n_anchor == 0:
            return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64), np.zeros(0), funnel
        anchors = rng.choice(m, size=n_anchor, replace=False, p=weights / weights.sum())
        cos_cone = math.cos(math.atan(cfg.friction_coef))
        cone = np.full(m, cos_cone)
        if known is not None:
            cone[known] = math.cos(math.atan(cfg.friction_coef) / 2)
        pi, pj, quality = [], [], []
        sq = np.einsum("mk,mk->m", points, points)
        pn = np.einsum("mk,mk->m", points, normals)  # p_j . n_j
        if scene.support_plane is not None:
            height = scene.height(points)
            reach = grip.width_margin / 2 + grip.finger_thickness  # the finger beyond a contact reaches this far
        found = 0
        for start in range(0, n_anchor, chunk):  # rounds also bound the (A, M) matrices to a few MB
            if found >= n_pairs:
                break
            a = anchors[start : start + chunk]
            funnel["anchors"] += a.size
            # All (A, M) terms from matrix products, no (A, M, 3) arrays: d = p_j - p_i,
            # |d|^2 = |p_j|^2 + |p_i|^2 - 2 p_i.p_j, d.n_i = p_j.n_i - p_i.n_i, d.n_j = p_j.n_j - p_i.n_j.
            dist = np.sqrt(np.maximum(sq[None, :] + sq[a, None] - 2 * points[a] @ points.T, 0.0))
            with np.errstate(invalid="ignore", divide="ignore"):
                # closing line vs inward normal at i, and vs outward normal at j
                cos_i = -(normals[a] @ points.T - pn[a, None]) / dist
                cos_j = (pn[None, :] - points[a] @ normals.T) / dist
            ok = (dist >= grip.min_width) & (dist <= grip.max_contact_width)
            funnel["within_width"] += int(ok.any(axis=1).sum())
            strict = np.maximum(cone[a, None], cone[None, :])  # a wall at either end narrows both cones
            ok &= (cos_i >= strict) & (cos_j >= strict)
            if lone is not None:
                # two walls only where neither stands deep under its seen top
                ok &= ~(known[a, None] & known[None, :] & (lone[a, None] | lone[None, :]))
            ok &= dist > 0
            funnel["antipodal"] += int(ok.any(axis=1).sum())
            if scene.support_plane is not None:
                # Drop pairs whose finger would sit under the plane: the point `reach` beyond each contact
                # along the closing line; its height changes by reach * (h_j - h_i) / |d|.
                with np.errstate(invalid="ignore", divide="ignore"):
                    rise = reach * (height[None, :] - height[a, None]) / dist
                # The finger tips reach at least min_depth past that point (straight down at best), so lower
                # pairs only give candidates that go through the plane.
                low = scene.plane_clearance + cfg.min_depth
                ok &= (height[a, None] - rise >= low) & (height[None, :] + rise >= low)
            funnel["above_plane"] += int(ok.any(axis=1).sum())
            # A random valid partner per anchor: argmax of random keys restricted to valid entries.
            keys = np.where(ok, rng.random(ok.shape), -1.0)
            best = np.argmax(keys, axis=1)
            has = ok[np.arange(a.size), best]
            rows = np.flatnonzero(has)
            found += rows.size
            pi.append(a[rows])
            pj.append(best[rows])
            worst_cos = np.minimum(cos_i[rows, best[rows]], cos_j[rows, best[rows]])
            quality.append(np.clip((worst_cos - cos_cone) / (1 - cos_cone), 0.0, 1.0))
        i, j, q = np.concatenate(pi), np.concatenate(pj), np.concatenate(quality)
        return i[:n_pairs], j[:n_pairs], q[:n_pairs], funnel

    def _approaches(self, closing: np.ndarray, plane: np.ndarray | None, rng: np.random.Generator) -> np.ndarray:
        """Approach directions (P, A, 3) perpendicular to the closing axes (P, 3)."""
        n_app = self.config.approaches_per_pair
        p = closing.shape[0]
        base = perpendicular(closing)
        span, start = 2 * math.pi, 0.0
        if plane is not None:
            down = -plane[:3]
            proj = down[None, :] - (closing @ down)[:, None] * closing
            norm = np.linalg.norm(proj, axis=1, keepdims=True)
            tilted = norm[:, 0] > 1e-3  # closing axis not parallel to the plane normal
            base[tilted] = proj[tilted] / norm[tilted]
            # Approaches spread over the half circle that faces the plane (never from below it).
            span, start = math.pi, -math.pi / 2
        other = np.cross(closing, base)
        angles = start + span * (np.arange(n_app)[None, :] + rng.random((p, 1))) / n_app  # (P, A), stratified
        if plane is not None:
            # The first is straight down the plane's normal (as near as the closing axis allows): a low
            # object is graspable only from there, with the finger tips just above the table.
            angles[:, 0] = 0.0
        return np.cos(angles)[..., None] * base[:, None, :] + np.sin(angles)[..., None] * other[:, None, :]

    def sample(
        self,
        target_points: np.ndarray,
        scene: SceneModel,
        target_affordance: np.ndarray | None = None,
        object_id: int = -1,
        known_normals: np.ndarray | None = None,
        lone: np.ndarray | None = None,
    ) -> tuple[GraspSet, SamplerStats]:
        """Collision-free antipodal grasps on the target, with confidence in `grasp_scores`.

        Args:
            target_points: (M, 3) finite points of the object to grasp (same points as scene.target_points).
            scene: the collision model (target + obstacles + optional support plane).
            target_affordance: (M,) in [0, 1]: biases where anchors are drawn, and gives each grasp its
                affordance at the grasp (mean over the target points between the fingers, the definition of
                ranking.affordance_at_grasps); None leaves affordances at 1.
            object_id: instance id written into the grasps.
            known_normals: (M, 3) outward unit normals where they are known (completion walls), NaN rows
                elsewhere; known rows replace the estimated normals and are not re-oriented.
            lone: (M,) bool, points with a known normal that may not pair with another such point (completion
                walls deep under what the camera saw).

        Returns:
            the free grasps (scores = grasp_scores x affordances, unsorted) and stats.
        """
        cfg, grip = self.config, self.gripper
        points = np.asarray(target_points, dtype=np.float64)
        stats = SamplerStats()
        if points.shape[0] < 2:
            return GraspSet.empty(), stats
        rng = np.random.default_rng(cfg.seed)
        normals = estimate_normals(points, cfg, scene.target_tree if len(scene.target_points) == len(points) else None)
        if known_normals is not None:
            known = np.asarray(known_normals, dtype=np.float64)
            if known.shape != points.shape:
                raise ValueError(f"known_normals must have shape {points.shape}, got {known.shape}")
            given = np.isfinite(known).all(axis=1)
            normals[given] = known[given]
        else:
            given = None
        if lone is not None:
            lone = np.asarray(lone, dtype=bool)
            if lone.shape != (len(points),):
                raise ValueError(f"lone must have shape ({len(points)},), got {lone.shape}")
            lone = None if given is None else lone & given  # only points with a known normal are walls
        i, j, quality, stats.pair_funnel = self._pairs(points, normals, target_affordance, scene, rng, given, lone)
        stats.anchors = stats.pair_funnel["anchors"]
        stats.antipodal_pairs = int(i.size)
        rim = rim_candidates(points, scene.support_plane,
                             RimConfig(enabled=cfg.rim_grasps, max_wall_tilt_deg=cfg.rim_max_wall_tilt_deg,
                                       hand_tilt_deg=cfg.rim_hand_tilt_deg), grip,
                             scene.plane_clearance)
        stats.rim_candidates = len(rim)
        if i.size == 0 and not len(rim):
            return GraspSet.empty(), stats

        closing = points[j] - points[i]
        contact_width = np.linalg.norm(closing, axis=1)
        closing /= contact_width[:, None]
        centre = (points[i] + points[j]) / 2
        approach = self._approaches(closing, scene.support_plane, rng)  # (P, A, 3)
        n_pairs, n_app, n_depth = i.size, approach.shape[1], len(cfg.depths)

        # Candidate order: pair-major, then approach, then depth; trimmed to num_candidates; rim pinches last.
        pair_idx = np.repeat(np.arange(n_pairs), n_app * n_depth)[: cfg.num_candidates]
        x = np.repeat(approach.reshape(-1, 3), n_depth, axis=0)[: cfg.num_candidates]
        depth = np.tile(np.asarray(cfg.depths), n_pairs * n_app)[: cfg.num_candidates]
        y = closing[pair_idx]
        rotations = np.concatenate([np.stack([x, y, np.cross(x, y)], axis=2).reshape(-1, 3, 3), rim.rotations])
        translations = np.concatenate([centre[pair_idx].reshape(-1, 3), rim.translations])
        widths = np.concatenate([grip.opening_for(contact_width[pair_idx]), rim.widths])
        depth = np.concatenate([depth, rim.depths])
        quality = np.concatenate([quality[pair_idx], rim.quality])
        contacts = np.concatenate([np.stack([points[i][pair_idx], points[j][pair_idx]], axis=1).reshape(-1, 2, 3),
                                   rim.contacts])
        # Near the table, go only as deep as the plane allows (a knife's handle is 2 cm tall).
        deepest = scene.max_depth(rotations, translations, widths, grip)
        depth = np.where(deepest >= cfg.min_depth, np.minimum(depth, deepest), depth)
        stats.candidates = int(len(depth))

        report = scene.check(rotations, translations, widths, depth, grip, clearance_ref=cfg.clearance_ref)
        free = report.free.copy()
        n_pair_candidates = len(depth) - len(rim)
        if free[:n_pair_candidates].any():
            free[n_pair_candidates:] = False  # rim pinches are the fallback: a free antipodal grasp comes first
        stats.collision_free = int(free.sum())
        stats.rejected = report.counts()
        g = len(depth)
        bg, local = report.between_grasp, report.between_local
        with np.errstate(invalid="ignore"):  # inf - inf for candidates with nothing between the fingers
            ext_x = group_max(bg, local[:, 0], g, -np.inf) - group_min(bg, local[:, 0], g, np.inf)
            ext_z = group_max(bg, local[:, 2], g, -np.inf) - group_min(bg, local[:, 2], g, np.inf)
        ext_x, ext_z = np.nan_to_num(ext_x, nan=0.0, neginf=0.0), np.nan_to_num(ext_z, nan=0.0, neginf=0.0)
        support = np.sqrt(np.clip(ext_x / grip.finger_length, 0.0, 1.0) * np.clip(ext_z / grip.finger_width, 0.0, 1.0))
        confidence = (
            cfg.weight_antipodal * quality
            + cfg.weight_support * support
            + cfg.weight_clearance * report.clearance / cfg.clearance_ref
        )
        if cfg.weight_centre > 0:
            confidence = confidence + cfg.weight_centre * centring(points, translations)
        affordance = np.ones(g)
        if target_affordance is not None:
            # Same definition as ranking.affordance_at_grasps, from the points the check already found.
            count = np.bincount(bg, minlength=g)
            total = np.bincount(
                bg, weights=np.asarray(target_affordance, np.float64)[report.between_point], minlength=g
            )
            affordance = np.divide(total, count, out=np.zeros(g), where=count > 0)
        grasps = GraspSet.create(
            rotations=rotations,
            translations=translations,
            widths=widths,
            heights=grip.finger_width,
            depths=depth,
            grasp_scores=np.clip(confidence, 0.0, 1.0),
            affordances=np.clip(affordance, 0.0, 1.0),
            object_ids=object_id,
            contacts=contacts,
        )
        return grasps[np.flatnonzero(free)], stats

    def __repr__(self) -> str:
        return f"AntipodalSampler({self.config!r}, {self.gripper!r})"


def centring(points: np.ndarray, centres: np.ndarray) -> np.ndarray:
    """1 at the centroid of `points` (M, 3), falling linearly to 0 at their radius, for each centre (G, 3).

    The radius is the 95th percentile of the points' distances from their centroid (robust to a few
    stray points); the centroid stands in for the centre of mass of an object of even density.
    """
    centroid = points.mean(axis=0)
    radius = max(float(np.percentile(np.linalg.norm(points - centroid, axis=1), 95)), 1e-6)
    return np.clip(1.0 - np.linalg.norm(centres - centroid, axis=1) / radius, 0.0, 1.0)


__all__ = ["FREE", "AntipodalConfig", "AntipodalSampler", "SamplerStats", "centring", "estimate_normals",
           "perpendicular"]
