"""The one interface every depth source implements: metric depth registered to the colour image."""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np
from compass_common.camera import Intrinsics

from compass_perception.backproject import valid_depth


@runtime_checkable
class DepthSource(Protocol):
    """Gives metric depth (H, W) float32, NaN where unknown, aligned with the colour image."""

    name: str

    def estimate(self, rgb: np.ndarray, depth_m: np.ndarray | None, intrinsics: Intrinsics) -> np.ndarray:
        """Depth in metres for rgb (H, W, 3) uint8; depth_m (H, W) is the sensor's depth when there is one."""
        ...


def check_depth(depth_m: np.ndarray, height: int, width: int, what: str = "depth image") -> np.ndarray:
    """Return depth_m as float32 (H, W) with 0/inf/negative set to NaN; ValueError when unusable."""
    depth_m = np.asarray(depth_m)
    if depth_m.ndim != 2:
        raise ValueError(f"{what} must be 2-D (H, W), got shape {depth_m.shape}")
    if depth_m.shape != (height, width):
        raise ValueError(
            f"{what} is {depth_m.shape[1]}x{depth_m.shape[0]} but the colour image is {width}x{height}; "
            "depth must be registered to colour"
        )
    if not np.issubdtype(depth_m.dtype, np.floating):
        raise ValueError(f"{what} must be float metres, got dtype {depth_m.dtype}; convert it first")
    depth_m = depth_m.astype(np.float32, copy=False)
    good = valid_depth(depth_m)
    if not good.any():
        raise ValueError(f"{what} has no valid pixel (all zero, negative or NaN)")
    return np.where(good, depth_m, np.float32(np.nan))
