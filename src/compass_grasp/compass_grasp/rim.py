"""Rim pinches: grasp candidates for dishes, the objects an antipodal pair cannot hold.

A plate lies flat, wider than the gripper opens in every direction, and its only graspable part is the lip:
a wall about a centimetre thick that rises 1-3 cm above the table and the plate's inside. The two faces of
that wall are not parallel (the inner one slopes up at 30-60 degrees) and the camera sees at most one of
them sharply, so no contact pair passes the friction-cone test, yet a hand pinching straight down over the
lip holds the plate (measured in the simulator). This module proposes those pinches: the hand comes down
along the support plane's normal, open to one of `openings`, centred over the lip with its closing axis running
outwards from the dish's centre, its finger tips below the lip's top and above the dish's inside and the
table; closing, the inner finger meets the inner slope and the outer finger the outer face.

A target is a dish when it stands at most `max_height` above the plane, is wider than the gripper's largest
contact width across its narrower horizontal axis, and, along a direction from its centre, its highest
point in the outer part of that direction (the lip) stands at least `min_drop` above the points under the
inner finger (the inside). A solid low object (a book, a box) has no such drop and gets
no rim pinch.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from compass_common.plane_fit import in_plane_axes

from compass_grasp.gripper import GripperConfig


@dataclass(frozen=True)
class RimConfig:
    """Settings of the rim pinches (metres).

    enabled: propose rim pinches at all.
    directions: directions from the dish's centre that are tried (one pinch at most each).
    max_height: a dish stands at most this high above the support plane.
    min_drop: the lip stands at least this far above the dish's inside.
    openings: finger openings the hand may come down with, centred on the lip; per direction the one that
        lets the finger tips deepest (the inner finger lands farther in, where a plate's inside is lower).
    max_depth, min_depth: finger tips at most / at least this far below the grasp centre.
    strip: half-width of the strip of points along each direction.
    below_top: the grasp centre is this far below the lip's highest point.
    inside_clearance: the inner finger's tips stay this far above the dish's inside.
    max_wall_tilt_deg: the lip's inner wall, where the inner pad meets it, leans at most this far from the
        pads' faces (from the vertical less the hand's tilt; a pinch on a wall that leans more squeezes the
        dish out as the hand lifts).
    hand_tilt_deg: the hand turns about the lip's tangent by this angle, its closing axis running outwards
        and down, its approach down and inwards: the outer finger comes in under a flared lip and the pads
        meet a leaning wall squarer than a straight-down pinch does; 0 comes straight down the plane's normal.
        Lowered in steps of TILT_STEP_DEG where the outer finger would not clear the plane (a low plate).
    """

    enabled: bool = True
    directions: int = 16
    max_height: float = 0.06
    min_drop: float = 0.008
    openings: tuple[float, ...] = (0.04, 0.055, 0.07)
    max_depth: float = 0.012
    min_depth: float = 0.004
    strip: float = 0.01
    below_top: float = 0.003
    inside_clearance: float = 0.003
    max_wall_tilt_deg: float = 45.0
    hand_tilt_deg: float = 25.0

    def __post_init__(self) -> None:
        if self.directions < 1:
            raise ValueError(f"RimConfig.directions must be >= 1, got {self.directions}")
        if not 0 < self.max_wall_tilt_deg <= 90:
            raise ValueError(f"RimConfig.max_wall_tilt_deg must be in (0, 90], got {self.max_wall_tilt_deg}")
        if not 0 <= self.hand_tilt_deg < 90:
            raise ValueError(f"RimConfig.hand_tilt_deg must be in [0, 90), got {self.hand_tilt_deg}")
        if not self.openings or any(not (math.isfinite(o) and o > 0) for o in self.openings):
            raise ValueError(f"RimConfig.openings must be positive numbers, got {self.openings}")
        for name in ("max_height", "min_drop", "max_depth", "min_depth", "strip"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"RimConfig.{name} must be > 0, got {value}")
        for name in ("below_top", "inside_clearance"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f"RimConfig.{name} must be >= 0, got {value}")


@dataclass
class RimCandidates:
    """G rim pinches of a target.

    Centres (G,3), rotations (G,3,3) (x approach, y closing), openings, depths (G,), quality in [0, 1]
    (G,): how square the pads meet the lip's inner wall (1: parallel, 0: max_wall_tilt_deg apart), and contacts
    (G,2,3): the innermost and outermost points the pads can meet, symmetric about the centre.
    """

    translations: np.ndarray
    rotations: np.ndarray
    widths: np.ndarray
    depths: np.ndarray
    quality: np.ndarray
    contacts: np.ndarray

    @staticmethod
    def empty() -> RimCandidates:
        """No candidate."""
        return RimCandidates(np.zeros((0, 3)), np.zeros((0, 3, 3)), np.zeros(0), np.zeros(0), np.zeros(0),
                             np.zeros((0, 2, 3)))

    def __len__(self) -> int:
        return len(self.depths)


def rim_candidates(points: np.ndarray, plane: np.ndarray | None, config: RimConfig, gripper: GripperConfig,
                   plane_clearance: float = 0.002) -> RimCandidates:
    """Rim pinches on a target (M,3) resting on `plane` ((4,), unit normal towards the free side).

    None without a plane, for a target that is no dish, or where no direction shows a lip.
    """
    pts = np.asarray(points, dtype=np.float64)
    if not config.enabled or plane is None or len(pts) < 20:
        return RimCandidates.empty()
    n = np.asarray(plane[:3], dtype=np.float64)
    h = pts @ n + float(plane[3])
    if float(np.percentile(h, 98)) > config.max_height:
        return RimCandidates.empty()
    e1, e2 = in_plane_axes(n)
    q = np.column_stack([pts @ e1, pts @ e2])
    mid = q.mean(axis=0)
    _, vecs = np.linalg.eigh(np.cov((q - mid).T))
    minor = (q - mid) @ vecs[:, 0]
    lo, hi = np.percentile(minor, [2, 98])
    if hi - lo <= gripper.max_contact_width:
        return RimCandidates.empty()  # narrow enough to close across: the antipodal pairs do
    major = (q - mid) @ vecs[:, 1]
    m_lo, m_hi = np.percentile(major, [2, 98])
    centre = mid + vecs[:, 0] * (lo + hi) / 2 + vecs[:, 1] * (m_lo + m_hi) / 2  # middle of the footprint

    out = {k: [] for k in ("t", "r", "d", "q", "c", "w")}
    cos_limit = math.cos(math.radians(config.max_wall_tilt_deg))
    rel = q - centre
    for angle in np.linspace(0.0, 2 * math.pi, config.directions, endpoint=False):
        d = np.array([math.cos(angle), math.sin(angle)])
        along, across = rel @ d, rel @ np.array([-d[1], d[0]])
        strip = (np.abs(across) <= config.strip) & (along > 0)
        if np.count_nonzero(strip) < 10:
            continue
        r, hs, idx = along[strip], h[strip], np.flatnonzero(strip)
        rim_zone = r >= 0.6 * r.max()
        k = np.flatnonzero(rim_zone)[np.argmax(hs[rim_zone])]
        r_lip, h_lip = float(r[k]), float(hs[k])
        top = h_lip - config.below_top
        best = None
        for opening in config.openings:  # the widest opening lets the inner finger down where the inside is low
            if opening > gripper.max_width:
                continue
            half = opening / 2
            inside = (r <= r_lip - half) & (r >= r_lip - half - gripper.finger_thickness)
            if np.count_nonzero(inside) < 3 or h_lip - float(np.median(hs[inside])) < config.min_drop:
                continue
            floor = max(float(hs[inside].max()), plane_clearance) + config.inside_clearance
            depth = min(config.max_depth, top - floor)
            wall = (r > r_lip - half) & (hs >= top - depth)  # what the pads can meet, lip included
            if depth < config.min_depth or not np.any(wall):
                continue
            inner, outer = float(r[wall].min()), float(r[wall].max())
            if outer - inner > opening - gripper.width_margin:
                continue  # a wall this thick is no lip
            mid = (inner + outer) / 2  # the hand centres on the wall: the inner finger comes down at mid - half
            under = (r <= mid - half) & (r >= mid - half - gripper.finger_thickness)
            if np.count_nonzero(under):
                depth = min(depth, top - float(hs[under].max()) - config.inside_clearance)
            if depth >= config.min_depth and (best is None or depth > best[1] + 1e-4):
                best = (opening, depth, mid, inner, outer)
        if best is None:
            continue
        opening, depth, mid, inner, outer = best
        half = opening / 2
        # The inner wall where the inner pad meets it: its lean from the vertical, from the medians of its
        # lower and upper halves (radius gained over height gained; robust to the depth noise and the
        # strip's width). The pinch holds only if friction takes that lean.
        band = (r <= inner + 0.006) & (r > r_lip - half) & (hs >= top - depth - 0.003) & (hs <= top + 0.003)
        if np.count_nonzero(band) < 6:
            continue
        hb, rb = hs[band], r[band]
        upper = hb >= np.median(hb)
        dh = float(np.median(hb[upper]) - np.median(hb[~upper])) if upper.any() and (~upper).any() else 0.0
        if dh < 2e-3:
            continue
        lean = float(np.median(rb[upper]) - np.median(rb[~upper])) / dh  # > 0: the wall leans outwards going up
        tilt = math.degrees(math.atan(max(lean, 0.0)))  # 0 = vertical (or overhanging) wall
        radial = d[0] * e1 + d[1] * e2
        centre3 = pts[idx[k]] + (mid - r_lip) * radial - config.below_top * n
        tilted = _tilt_hand(top, depth, opening, outer - inner, config, gripper, plane_clearance)
        if tilted is None:
            continue
        hand_tilt, opening, depth = tilted
        off_square = abs(tilt - hand_tilt)  # how far the pads' faces stand from the wall's
        if off_square > config.max_wall_tilt_deg:
            continue
        b = math.radians(hand_tilt)
        closing = math.cos(b) * radial - math.sin(b) * n  # outwards, and down by the tilt
        approach = -math.cos(b) * n - math.sin(b) * radial  # down, and inwards by the tilt
        rot = np.column_stack([approach, closing, np.cross(approach, closing)])
        out["t"].append(centre3)
        out["r"].append(rot)
        out["d"].append(depth)
        square = math.cos(math.radians(off_square))
        out["q"].append(float(np.clip((square - cos_limit) / (1 - cos_limit), 0.0, 1.0)))
        out["w"].append(opening)
        out["c"].append([centre3 - (outer - inner) / 2 * radial, centre3 + (outer - inner) / 2 * radial])
    if not out["t"]:
        return RimCandidates.empty()
    return RimCandidates(np.asarray(out["t"]), np.asarray(out["r"]), np.asarray(out["w"]),
                         np.asarray(out["d"]), np.asarray(out["q"]), np.asarray(out["c"]))


#: The hand's tilt is lowered in these steps (degrees) until the outer finger clears the plane.
TILT_STEP_DEG = 5.0


def _tilt_hand(top: float, depth: float, opening: float, wall: float, config: RimConfig, gripper: GripperConfig,
               plane_clearance: float) -> tuple[float, float, float] | None:
    """(tilt in degrees, opening, depth) of a pinch whose centre stands `top` above the plane; None: none fits.

    Turned about the lip's tangent, the outer finger hangs lower than the centre by (opening / 2 + finger
    thickness) x sin(tilt): the hand opens only as wide as the `wall` needs, and where even then the tips
    would not reach min_depth with that finger above the plane, the tilt is lowered (a low plate gets less).
    """
    clear = [o for o in config.openings if wall <= o - gripper.width_margin and o <= gripper.max_width]
    narrow = min(clear) if clear else opening
    tilt = config.hand_tilt_deg
    while tilt > 0:
        b = math.radians(tilt)
        above = top - (narrow / 2 + gripper.finger_thickness) * math.sin(b) - plane_clearance
        reach = min(depth, above / math.cos(b))
        if reach >= config.min_depth:
            return tilt, narrow, reach
        tilt = max(0.0, tilt - TILT_STEP_DEG)
    return (0.0, opening, depth) if depth >= config.min_depth else None


__all__ = ["RimCandidates", "RimConfig", "rim_candidates"]
