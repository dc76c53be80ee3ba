"""Procedural triangle meshes: primitives (primitives.py) and part-labelled objects by family.

Each object builder (kitchen.py, tools.py, devices.py, furniture.py) returns its parts in its resting
pose on the z=0 plane, z up, with metric sizes drawn per instance from realistic ranges. This module
keeps the one import path for all of them.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from . import devices, furniture, kitchen, tools
from .primitives import (
    Mesh,
    Parts,
    arc,
    box,
    cylinder,
    ellipse,
    ellipsoid,
    extrude,
    lathe,
    ring,
    rot_x,
    rot_y,
    rot_z,
    rounded_rect,
    tube,
    wall_profile,
)

__all__ = [
    "BUILDERS", "build_object", "Mesh", "Parts", "arc", "box", "cylinder", "ellipse", "ellipsoid", "extrude",
    "lathe", "ring", "rot_x", "rot_y", "rot_z", "rounded_rect", "tube", "wall_profile"
]

#: Mesh builder of every category (keys equal vocabulary.CATEGORIES).
BUILDERS: dict[str, Callable[[np.random.Generator], Parts]] = {
    **kitchen.BUILDERS, **tools.BUILDERS, **devices.BUILDERS, **furniture.BUILDERS
}


def build_object(category: str, rng: np.random.Generator) -> Parts:
    """Parts of one random instance of `category`, resting on z=0 and centred in xy."""
    if category not in BUILDERS:
        raise ValueError(f"unknown category {category!r}; known: {sorted(BUILDERS)}")
    parts = BUILDERS[category](rng)
    allv = np.concatenate([m.v[np.unique(m.f)] for m in parts.values()])
    lo, hi = allv.min(axis=0), allv.max(axis=0)
    shift = np.array([-(lo[0] + hi[0]) / 2, -(lo[1] + hi[1]) / 2, -lo[2]])
    return {k: m.transformed(t=shift) for k, m in parts.items()}
