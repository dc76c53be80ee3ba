"""Pinhole camera intrinsics: the one camera model every part of Compass shares.

Pixel-centre convention: pixel (u, v) (column, row, zero-based) covers [u, u+1) x [v, v+1) and its
centre is at (u + 0.5, v + 0.5) in continuous image coordinates. ROS CameraInfo's K follows the OpenCV
convention where the centre of pixel (u, v) is at (u, v); `from_camera_info_k` therefore keeps cx, cy as
given and back-projection uses integer pixel indices directly (x = (u - cx) z / fx). Renderers that cast
rays through (u + 0.5, v + 0.5) must subtract 0.5 from cx, cy when they emit a CameraInfo.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Intrinsics:
    """Pinhole intrinsics in pixels for an image of width x height (OpenCV centre convention)."""

    fx: float
    fy: float
    cx: float
    cy: float
    width: int
    height: int

    def __post_init__(self) -> None:
        if not (np.isfinite([self.fx, self.fy, self.cx, self.cy]).all() and self.fx > 0 and self.fy > 0):
            raise ValueError(
                f"intrinsics need finite fx, fy > 0 and finite cx, cy; got fx={self.fx} fy={self.fy} "
                f"cx={self.cx} cy={self.cy}"
            )
        if self.width <= 0 or self.height <= 0:
            raise ValueError(f"image size must be positive, got {self.width}x{self.height}")

    @property
    def matrix(self) -> np.ndarray:
        """The 3x3 camera matrix K."""
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    def check_image(self, height: int, width: int, what: str = "image") -> None:
        """Raise ValueError when an image of height x width does not match these intrinsics."""
        if (height, width) != (self.height, self.width):
            raise ValueError(
                f"{what} is {width}x{height} but the camera intrinsics are for "
                f"{self.width}x{self.height}; CameraInfo and image do not match"
            )
