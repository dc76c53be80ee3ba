"""Ranking of grasps by the paper's rule: final score = grasp confidence x affordance at the grasp.

Affordance at a grasp: the mean predicted affordance of the target object's points that lie inside the
grasp's closing region, the box between the two fingers (x from depth - finger_length to depth,
|y| <= width / 2, |z| <= finger_width / 2 in the gripper frame). Those are the points the fingers close
on, so the mean says how much of what the hand holds is the part the intent asks for. A grasp whose
closing region holds no target point gets affordance 0. The same definition serves every backend.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from compass_grasp.collision import closing_region_points
from compass_grasp.grasp_set import GraspSet
from compass_grasp.gripper import GripperConfig


def affordance_at_grasps(
    grasps: GraspSet,
    target_points: np.ndarray,
    target_affordance: np.ndarray,
    gripper: GripperConfig,
    tree: cKDTree | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Mean affordance of the target points between the fingers, per grasp.

    Args:
        grasps: G grasps (rotations, translations, widths, depths are used).
        target_points: (M, 3) the target object's points.
        target_affordance: (M,) their affordance in [0, 1].
        gripper: finger dimensions (the closing region depends on finger length and width).
        tree: a KD-tree over target_points, to reuse one already built.

    Returns:
        affordance (G,) in [0, 1] (0 where no point is between the fingers) and the number of target
        points between the fingers (G,).
    """
    g = len(grasps)
    if g == 0 or len(target_points) == 0:
        return np.zeros(g), np.zeros(g, dtype=np.int64)
    tree = tree if tree is not None else cKDTree(target_points)
    box, point, _ = closing_region_points(
        tree, target_points, grasps.rotations, grasps.translations, grasps.widths, grasps.depths, gripper
    )
    count = np.bincount(box, minlength=g)
    total = np.bincount(box, weights=np.asarray(target_affordance, dtype=np.float64)[point], minlength=g)
    mean = np.divide(total, count, out=np.zeros(g), where=count > 0)
    return np.clip(mean, 0.0, 1.0), count


def rank_grasps(grasps: GraspSet, affordance: np.ndarray, confidence_exponent: float = 1.0) -> GraspSet:
    """Copy of `grasps` with `affordances` set, `scores` = grasp_scores ** e x affordances, sorted best first.

    e = 1 is the paper's rule; e > 1 weighs how well a grasp holds more than where it holds.
    """
    affordance = np.asarray(affordance, dtype=np.float64)
    if affordance.shape != (len(grasps),):
        raise ValueError(f"affordance must be ({len(grasps)},), got {affordance.shape}")
    out = grasps[np.arange(len(grasps))]
    out.affordances = affordance
    out.scores = out.grasp_scores ** confidence_exponent * affordance
    return out.sort_by_score()
