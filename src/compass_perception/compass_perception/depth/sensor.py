"""Depth from a depth camera registered to colour: 16UC1 millimetres or 32FC1 metres."""

from __future__ import annotations

import numpy as np
from compass_common.camera import Intrinsics

from compass_perception.depth.base import check_depth


def raw_depth_to_metres(raw: np.ndarray, scale: float | None = None) -> np.ndarray:
    """Metric depth (H, W) float32 from a raw depth image (H, W); 0 and non-finite become NaN.

    Integer images (16UC1) are multiplied by ``scale`` (default 0.001: millimetres); float images (32FC1)
    by ``scale`` (default 1.0: already metres).
    """
    raw = np.asarray(raw)
    if raw.ndim == 3 and raw.shape[2] == 1:
        raw = raw[..., 0]
    if raw.ndim != 2:
        raise ValueError(f"a depth image must be (H, W), got shape {raw.shape}")
    if np.issubdtype(raw.dtype, np.integer):
        scale = 0.001 if scale is None else scale
    elif np.issubdtype(raw.dtype, np.floating):
        scale = 1.0 if scale is None else scale
    else:
        raise ValueError(f"unsupported depth dtype {raw.dtype}; expected uint16 (mm) or float32 (m)")
    if not (np.isfinite(scale) and scale > 0):
        raise ValueError(f"depth scale must be a positive number of metres per unit, got {scale}")
    depth = raw.astype(np.float32) * np.float32(scale)
    with np.errstate(invalid="ignore"):
        return np.where(np.isfinite(depth) & (depth > 0), depth, np.float32(np.nan))


class SensorDepth:
    """Passes the camera's own depth through, after checking its size and that it holds valid pixels."""

    name = "sensor"

    def estimate(self, rgb: np.ndarray, depth_m: np.ndarray | None, intrinsics: Intrinsics) -> np.ndarray:
        """The sensor depth (H, W) float32 metres, NaN where invalid; ValueError when missing or unusable."""
        if depth_m is None:
            raise ValueError("depth source 'sensor' needs a depth image, but the frame has none (subscribe "
                             "the depth topic, pass --depth, or use depth source 'depth_anything')")
        return check_depth(depth_m, rgb.shape[0], rgb.shape[1])
