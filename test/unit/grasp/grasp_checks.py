"""Independent brute-force checks of grasps for the grasp tests (no KD-tree, no code shared with the checker)."""

from __future__ import annotations

import itertools

import numpy as np
from compass_grasp.gripper import GripperConfig

CORNERS = np.array(list(itertools.product((-0.5, 0.5), repeat=3)))


def part_boxes(gripper: GripperConfig, width: float, depth: float) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """(lo, hi) corners in the gripper frame of each part, written out from the gripper's definition."""
    tip, base = depth, depth - gripper.finger_length
    hz = gripper.finger_width / 2
    t = gripper.finger_thickness
    return {
        "left": (np.array([base, width / 2, -hz]), np.array([tip, width / 2 + t, hz])),
        "right": (np.array([base, -width / 2 - t, -hz]), np.array([tip, -width / 2, hz])),
        "palm": (
            np.array([base - gripper.palm_depth, -gripper.palm_width / 2, -gripper.palm_height / 2]),
            np.array([base, gripper.palm_width / 2, gripper.palm_height / 2]),
        ),
        "between": (np.array([base, -width / 2, -hz]), np.array([tip, width / 2, hz])),
    }


def to_gripper(points: np.ndarray, rotation: np.ndarray, translation: np.ndarray) -> np.ndarray:
    """Points (P, 3) in the frame of one grasp."""
    return (points - translation) @ rotation


def inside(local: np.ndarray, box: tuple[np.ndarray, np.ndarray]) -> np.ndarray:
    """(P,) bool, points inside the closed box."""
    lo, hi = box
    return np.all((local >= lo) & (local <= hi), axis=1)


def collisions(grasps, gripper: GripperConfig, target: np.ndarray, obstacles: np.ndarray) -> list[str]:
    """Human-readable list of collisions of every grasp against every point (empty list = all clear)."""
    problems = []
    for k in range(len(grasps)):
        boxes = part_boxes(gripper, grasps.widths[k], grasps.depths[k])
        rot, trans = grasps.rotations[k], grasps.translations[k]
        lt, lo = to_gripper(target, rot, trans), to_gripper(obstacles, rot, trans)
        for part in ("left", "right", "palm"):
            n_t, n_o = int(inside(lt, boxes[part]).sum()), int(inside(lo, boxes[part]).sum())
            if n_t or n_o:
                problems.append(f"grasp {k}: {part} holds {n_t} target and {n_o} obstacle points")
        n_between = int(inside(lo, boxes["between"]).sum())
        if n_between:
            problems.append(f"grasp {k}: {n_between} obstacle points between the fingers")
    return problems


def lowest_corner_height(grasps, gripper: GripperConfig, up: np.ndarray, offset: float = 0.0) -> np.ndarray:
    """(G,) lowest height above the plane up . p + offset = 0 of any corner of fingers and palm."""
    out = np.zeros(len(grasps))
    for k in range(len(grasps)):
        boxes = part_boxes(gripper, grasps.widths[k], grasps.depths[k])
        corners = [lo + (hi - lo) * (CORNERS + 0.5) for part, (lo, hi) in boxes.items() if part != "between"]
        world = np.concatenate(corners) @ grasps.rotations[k].T + grasps.translations[k]
        out[k] = float((world @ up + offset).min())
    return out
