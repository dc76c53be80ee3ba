"""Colours for affordance heat maps (RViz clouds, overlay pictures): one colour map for the whole stack."""

from __future__ import annotations

import numpy as np

# Grey-blue for no affordance through yellow to red for full affordance; readable on dark and light.
_STOPS = np.array([0.0, 0.35, 0.7, 1.0])
_COLOURS = np.array([[70, 90, 140], [60, 170, 200], [250, 210, 60], [220, 30, 30]], dtype=np.float64)


def heat_colors(values: np.ndarray) -> np.ndarray:
    """(N,) values in [0, 1] (clipped; NaN -> 0) -> (N, 3) uint8 RGB."""
    v = np.nan_to_num(np.asarray(values, dtype=np.float64), nan=0.0).clip(0.0, 1.0)
    return np.stack([np.interp(v, _STOPS, _COLOURS[:, c]) for c in range(3)], axis=-1).round().astype(np.uint8)
