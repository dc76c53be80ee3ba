"""The support surface of a tabletop frame: which RANSAC plane is the table, and a metric frame on it.

The table need not be the largest plane in view (a wall behind it, a large box): up to `candidates`
planes are peeled off one after another, and the table is the one with the most inliers among those
whose normal (oriented towards the camera) lies within `max_tilt_deg` of `up_hint`, the direction the
camera expects "up" to be in its optical frame. For a camera looking down on a table, up is towards
the image top and the camera: (0, -1, -1) / sqrt(2) covers cameras from level to straight down, and
keeps a wall facing a camera that looks 15 degrees or more downwards out.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from compass_common.plane_fit import ransac_plane


@dataclass(frozen=True)
class TableFrame:
    """Plane [a, b, c, d] (unit normal towards the camera) and a frame on it: origin, x and y axes (3,).

    The origin is where the camera's optical axis meets the plane; x is the camera's x axis laid on
    the plane, y = normal x x (away from the camera for a camera looking down).
    """

    plane: np.ndarray
    origin: np.ndarray
    x_axis: np.ndarray
    y_axis: np.ndarray

    @property
    def normal(self) -> np.ndarray:
        """Unit normal (3,) towards the camera."""
        return self.plane[:3]

    def height(self, xyz: np.ndarray) -> np.ndarray:
        """Signed height (...,) of points xyz (..., 3) above the plane (NaN stays NaN)."""
        return xyz @ self.plane[:3].astype(np.float32) + np.float32(self.plane[3])

    def local(self, xyz: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(x, y) (...,) of points xyz (..., 3) in the table frame."""
        rel = xyz - self.origin.astype(np.float32)
        return rel @ self.x_axis.astype(np.float32), rel @ self.y_axis.astype(np.float32)


def table_frame(plane: np.ndarray) -> TableFrame:
    """The TableFrame of a plane with a unit normal oriented towards the camera (origin)."""
    normal, offset = plane[:3].astype(np.float64), float(plane[3])
    along = normal[2]  # optical axis (0, 0, 1) meets the plane at t = -offset / along
    origin = np.array([0.0, 0.0, -offset / along]) if abs(along) > 1e-6 else -offset * normal
    x = np.array([1.0, 0.0, 0.0]) - normal[0] * normal
    if np.linalg.norm(x) < 1e-6:
        x = np.array([0.0, 1.0, 0.0]) - normal[1] * normal
    x /= np.linalg.norm(x)
    return TableFrame(np.append(normal, offset), origin, x, np.cross(normal, x))


def select_support_plane(points: np.ndarray, distance: float, iterations: int, seed: int, max_points: int,
                         candidates: int, up_hint: np.ndarray, max_tilt_deg: float,
                         min_share: float = 0.05) -> tuple[np.ndarray, bool, list[np.ndarray]]:
    """The table plane (4,) (unit normal towards the camera) among up to `candidates` sequential RANSAC planes.

    Returns (plane, upright, walls): upright is False when no candidate is within `max_tilt_deg` of
    `up_hint` and the largest plane was taken instead; walls are the candidates that are not upright
    (a wall, a cabinet's side), whose points are no objects. A candidate needs `min_share` of the points
    as inliers; the fit uses at most `max_points` of them.
    """
    up = np.asarray(up_hint, np.float64)
    up = up / np.linalg.norm(up)
    cos_tilt = np.cos(np.radians(max_tilt_deg))
    points = np.asarray(points)
    remaining = points[:: max(1, -(-points.shape[0] // max_points))]  # an even subset: the fit's cost is bounded
    total = remaining.shape[0]
    found: list[tuple[np.ndarray, int]] = []
    for k in range(candidates):
        if remaining.shape[0] < 3:
            break
        plane, inliers = ransac_plane(remaining, distance, iterations, seed + k, max_score_points=max_points)
        plane = -plane if plane[3] < 0 else plane
        if found and inliers.sum() < min_share * total:
            break
        found.append((plane, int(inliers.sum())))
        remaining = remaining[~inliers]
    upright = [(p, n) for p, n in found if p[:3] @ up >= cos_tilt]
    walls = [p for p, _ in found if p[:3] @ up < cos_tilt]
    if upright:
        return max(upright, key=lambda c: c[1])[0], True, walls
    return found[0][0], False, walls[1:]
