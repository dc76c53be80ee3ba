"""Gravity alignment: rotate camera-frame clouds so that the table normal is +z before CompassNet.

CompassNet is trained on table-frame scenes (z up, any yaw): it normalises position and scale itself but
not orientation, so a camera-frame cloud (z forward, y down) is rotated first. The up direction comes
from the support plane of the scene cloud (RANSAC, normal towards the camera), or from a fixed
camera-frame vector when the mount is known. Per-point outputs do not depend on the rotation, so
nothing has to be rotated back.
"""

from __future__ import annotations

import numpy as np

from compass_perception.segmentation.geometric import GeometricConfig, fit_support_plane

#: A level camera's up direction in its optical frame (x right, y down, z forward).
LEVEL_CAMERA_UP = (0.0, -1.0, 0.0)


def up_from_scene(scene_points: np.ndarray, min_points: int = 100, min_inliers: float = 0.2,
                  plane_distance: float = 0.01) -> np.ndarray | None:
    """Unit normal (3,) of the dominant plane, pointing to the camera side; None when no plane is clear.

    Args:
        scene_points: (S, 3) camera-frame scene cloud (objects and table), metres.
        min_points: fewer finite points than this give None.
        min_inliers: the plane must explain at least this share of the points.
        plane_distance: RANSAC inlier distance, metres.
    """
    pts = np.asarray(scene_points, dtype=np.float64)
    pts = pts[np.isfinite(pts).all(axis=1)] if pts.size else pts.reshape(0, 3)
    if len(pts) < min_points:
        return None
    config = GeometricConfig(plane_distance=plane_distance)
    plane = fit_support_plane(pts, config)
    inliers = np.abs(pts @ plane[:3] + plane[3]) < plane_distance
    if inliers.mean() < min_inliers:
        return None
    return plane[:3] / np.linalg.norm(plane[:3])


def rotation_to_z(up: np.ndarray) -> np.ndarray:
    """Rotation (3, 3) taking the unit vector `up` to +z (Rodrigues; the yaw left free is arbitrary)."""
    up = np.asarray(up, dtype=np.float64)
    norm = np.linalg.norm(up)
    if not np.isfinite(norm) or norm < 1e-9:
        raise ValueError(f"up vector must be non-zero and finite, got {up.tolist()}")
    a = up / norm
    z = np.array([0.0, 0.0, 1.0])
    v = np.cross(a, z)
    c = float(a @ z)
    if np.linalg.norm(v) < 1e-9:
        return np.eye(3) if c > 0 else np.diag([1.0, -1.0, -1.0])
    vx = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    return np.eye(3) + vx + vx @ vx * (1.0 / (1.0 + c))


def gravity_align(points: np.ndarray, scene_points: np.ndarray | None = None,
                  fallback_up: tuple[float, float, float] = LEVEL_CAMERA_UP) -> tuple[np.ndarray, str]:
    """Rotate (N, 3) points so that up is +z; returns (rotated float32 points, "scene plane" | "fallback").

    The up vector is the scene's support-plane normal when `scene_points` shows one, else `fallback_up`.
    """
    up = up_from_scene(scene_points) if scene_points is not None else None
    source = "scene plane"
    if up is None:
        up, source = np.asarray(fallback_up, dtype=np.float64), "fallback"
    rot = rotation_to_z(up)
    return (np.asarray(points, dtype=np.float64) @ rot.T).astype(np.float32), source
