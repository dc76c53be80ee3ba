"""Depth sanity: is a depth map plausibly in metres? (pure numpy; shared by perception_node and the CLI).

API (perception_node calls it on every frame; perception.py / perceive_cli.py may call it for --depth-scale):

    check_depth_units(depth_m, median_range=(0.1, 10.0)) -> DepthSanity
        depth_m: (H, W) float depth already converted to metres; NaN, inf and <= 0 mean "no return".
        median_range: (low, high) metres the median valid depth of a real scene falls in.
        DepthSanity.ok is False when the median valid depth is outside median_range; then
        `likely` names the probable unit mistake and `message` is one sentence for a log line / error.
        A map with no valid pixel is ok here (nothing to judge): callers reject empty depth themselves.

The unit mistakes tried, in order: millimetres read as metres (x 0.001), metres read as millimetres
(x 1000), centimetres read as metres (x 0.01). The first factor that brings the median into range is
reported as the likely cause, with the scale that would fix it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: (factor that fixes the data, what went wrong) in the order they are tried.
UNIT_MISTAKES: tuple[tuple[float, str], ...] = (
    (1e-3, "millimetres read as metres (32FC1 must be metres; 16UC1 is millimetres)"),
    (1e3, "metres read as millimetres (16UC1 must be millimetres; 32FC1 is metres)"),
    (1e-2, "centimetres read as metres"),
)


@dataclass(frozen=True)
class DepthSanity:
    """Verdict of check_depth_units: ok, the median valid depth (m, NaN when none) and the likely mistake."""

    ok: bool
    median_m: float
    valid_fraction: float
    likely: str = ""
    fix_factor: float = 1.0
    message: str = ""


def check_depth_units(depth_m: np.ndarray, median_range: tuple[float, float] = (0.1, 10.0)) -> DepthSanity:
    """Judge whether `depth_m` ((H, W), metres) has a plausible median; see the module docstring."""
    low, high = float(median_range[0]), float(median_range[1])
    if not 0.0 <= low < high:
        raise ValueError(f"median_range must be 0 <= low < high, got {median_range}")
    depth = np.asarray(depth_m, dtype=np.float64)
    valid = np.isfinite(depth) & (depth > 0)
    fraction = float(valid.mean()) if depth.size else 0.0
    if not valid.any():
        return DepthSanity(True, float("nan"), fraction)
    median = float(np.median(depth[valid]))
    if low <= median <= high:
        return DepthSanity(True, median, fraction)
    for factor, mistake in UNIT_MISTAKES:
        if low <= median * factor <= high:
            return DepthSanity(
                False, median, fraction, mistake, factor,
                f"median valid depth {median:.4g} m is outside [{low:g}, {high:g}] m: likely {mistake}; "
                f"scaled by {factor:g} it would be {median * factor:.3g} m",
            )
    return DepthSanity(False, median, fraction, "unknown unit", 1.0,
                       f"median valid depth {median:.4g} m is outside [{low:g}, {high:g}] m and no unit "
                       f"mistake (x0.001, x1000, x0.01) explains it")
