"""Rim pinches (compass_grasp.rim): proposed on a dish's lip, nowhere else, and collision-free in the sampler."""

import numpy as np
import pytest
from compass_grasp.antipodal import AntipodalConfig, AntipodalSampler
from compass_grasp.collision import SceneModel
from compass_grasp.gripper import GripperConfig
from compass_grasp.rim import RimConfig, rim_candidates

PLANE = np.array([0.0, 0.0, 1.0, 0.0])  # the table z = 0, z up


def _rim_opening(widths: np.ndarray) -> np.ndarray:
    """Which grasp widths are one of the rim pinches' openings (how a returned pinch is told apart)."""
    return np.isin(np.round(widths, 6), np.round(RimConfig().openings, 6))


def dish(radius=0.1, flat=0.092, lip=0.025, floor=0.008, spacing=0.002, seed=0) -> np.ndarray:
    """Top surface of a plate as a camera above sees it: flat inside, rising to a lip at `radius`.

    By default the lip rises 1.7 cm over 8 mm: its inner wall leans 25 degrees from the vertical.
    """
    rng = np.random.default_rng(seed)
    g = np.arange(-radius, radius + 1e-9, spacing)
    x, y = np.meshgrid(g, g)
    r = np.hypot(x, y).ravel()
    keep = r <= radius
    r, x, y = r[keep], x.ravel()[keep], y.ravel()[keep]
    z = np.where(r <= flat, floor, floor + (lip - floor) * (r - flat) / (radius - flat))
    return np.column_stack([x, y, z + rng.normal(0, 0.0005, len(z))])


def test_a_dish_gets_rim_pinches_over_its_lip_tilted_outwards():
    """On a 20 cm plate every direction gives a pinch on the lip, closing outwards and down by the hand's tilt.

    The approach comes down and inwards by the same angle; the outer finger, which hangs lowest, stays above
    the table and the inner finger's tips above the plate's inside.
    """
    pts, cfg, grip = dish(), RimConfig(), GripperConfig()
    rim = rim_candidates(pts, PLANE, cfg, grip)
    assert len(rim) >= 12
    b = np.radians(cfg.hand_tilt_deg)
    approach, closing = rim.rotations[:, :, 0], rim.rotations[:, :, 1]
    radial = rim.translations[:, :2] / np.linalg.norm(rim.translations[:, :2], axis=1, keepdims=True)
    np.testing.assert_allclose(approach[:, 2], -np.cos(b), atol=1e-9)
    np.testing.assert_allclose(closing[:, 2], -np.sin(b), atol=1e-9)
    assert np.all(np.einsum("ij,ij->i", closing[:, :2], radial) > 0.95 * np.cos(b))  # closing runs outwards
    assert np.all(np.einsum("ij,ij->i", approach[:, :2], radial) < -0.95 * np.sin(b))  # coming in over the lip
    np.testing.assert_allclose(np.linalg.det(rim.rotations), 1.0, atol=1e-9)
    r = np.linalg.norm(rim.translations[:, :2], axis=1)
    assert np.all((r > 0.085) & (r < 0.101)), r
    tips = rim.translations + rim.depths[:, None] * approach
    outer_low = tips[:, 2] - (rim.widths / 2 + grip.finger_thickness) * np.sin(b)
    assert np.all(outer_low > 0.0), outer_low  # the outer finger's outer face clears the table
    inner_tips = tips - (rim.widths / 2)[:, None] * closing
    assert np.all(inner_tips[:, 2] > 0.008)  # the inner finger above the plate's inside
    assert np.all(rim.depths <= cfg.max_depth)
    np.testing.assert_allclose(rim.contacts.mean(axis=1), rim.translations, atol=1e-12)
    assert np.all((rim.quality > 0) & (rim.quality <= 1))


def test_without_the_hand_tilt_a_rim_pinch_comes_straight_down():
    """hand_tilt_deg 0: approach along the plane's normal, closing horizontal and outwards."""
    pts = dish()
    rim = rim_candidates(pts, PLANE, RimConfig(hand_tilt_deg=0.0), GripperConfig())
    assert len(rim) >= 12
    np.testing.assert_allclose(rim.rotations[:, :, 0], np.tile([0.0, 0.0, -1.0], (len(rim), 1)), atol=1e-9)
    radial = rim.translations[:, :2] / np.linalg.norm(rim.translations[:, :2], axis=1, keepdims=True)
    assert np.all(np.einsum("ij,ij->i", rim.rotations[:, :2, 1], radial) > 0.95)
    tips = rim.translations[:, 2] - rim.depths
    assert np.all(tips > 0.008)


@pytest.mark.parametrize("case", ["solid_box", "narrow", "tall", "no_plane", "disabled", "shallow", "sloped",
                                  "sloped_untilted"])
def test_no_rim_pinch_where_there_is_no_lip(case):
    """No pinch on a solid low box, a narrow, a tall or a shallow dish, without a plane, or disabled.

    Nor where the lip's inner wall leans more than max_wall_tilt_deg from the pads' faces (the dish would
    squeeze out): 76 degrees from the vertical against the tilted hand, 60 against a hand coming straight down.
    """
    cfg, plane = RimConfig(), PLANE
    if case == "solid_box":
        g = np.arange(-0.1, 0.1, 0.004)
        x, y = np.meshgrid(g, g)
        pts = np.column_stack([x.ravel(), y.ravel(), np.full(x.size, 0.03)])
    elif case == "narrow":
        pts = dish(radius=0.035, flat=0.025)
    elif case == "tall":
        pts = dish(lip=0.09)
    elif case == "shallow":
        pts = dish(lip=0.012, floor=0.008)
    elif case == "sloped":
        pts = dish(flat=0.03)  # 1.7 cm over 7 cm: 76 degrees, 51 from the pads at the default 25 degree tilt
    elif case == "sloped_untilted":
        pts, cfg = dish(flat=0.07), RimConfig(hand_tilt_deg=0.0)  # 1.7 cm over 3 cm: 60 degrees
    else:
        pts = dish()
        plane = None if case == "no_plane" else PLANE
        cfg = RimConfig(enabled=case != "disabled")
    assert len(rim_candidates(pts, plane, cfg, GripperConfig())) == 0


def test_rim_config_is_validated():
    with pytest.raises(ValueError, match="directions"):
        RimConfig(directions=0)
    with pytest.raises(ValueError, match="openings"):
        RimConfig(openings=(0.04, -0.01))
    with pytest.raises(ValueError, match="hand_tilt_deg"):
        RimConfig(hand_tilt_deg=90.0)
    with pytest.raises(ValueError, match="rim_hand_tilt_deg"):
        AntipodalConfig(rim_hand_tilt_deg=-1.0)


def test_the_sampler_returns_collision_free_rim_pinches_on_a_plate_and_none_when_disabled():
    """Through AntipodalSampler with the table as support plane: rim pinches survive its collision check."""
    pts = dish()
    scene = SceneModel(pts, np.zeros((0, 3)), PLANE, 0.001)
    on, stats = AntipodalSampler(AntipodalConfig(normal_orientation="camera", camera_position=(0.0, -0.5, 0.5)),
                                 GripperConfig()).sample(pts, scene)
    assert stats.rim_candidates >= 12
    tilted = np.abs(on.rotations[:, 2, 0] + np.cos(np.radians(RimConfig().hand_tilt_deg))) < 1e-6
    rim_width = _rim_opening(on.widths)
    assert np.count_nonzero(tilted & rim_width) >= 6
    off, stats_off = AntipodalSampler(AntipodalConfig(normal_orientation="camera", camera_position=(0.0, -0.5, 0.5),
                                                      rim_grasps=False), GripperConfig()).sample(pts, scene)
    assert stats_off.rim_candidates == 0
    rim_width_off = _rim_opening(off.widths)
    tilted_off = np.abs(off.rotations[:, 2, 0] + np.cos(np.radians(RimConfig().hand_tilt_deg))) < 1e-6
    assert not np.any(tilted_off & rim_width_off)


def test_rim_pinches_are_only_a_fallback_when_an_antipodal_grasp_is_free():
    """Rim pinches are a fallback: not returned while an antipodal grasp is free.

    A bowl-like dish whose thin vertical wall the cloud shows on both faces: pairs across the wall are free.
    """
    floor = dish(radius=0.08, flat=0.079, lip=0.008)  # the flat inside at 8 mm
    ang = np.linspace(0, 2 * np.pi, 160, endpoint=False)
    z = np.arange(0.008, 0.045, 0.003)
    a, zz = np.meshgrid(ang, z)
    walls = [np.column_stack([r * np.cos(a.ravel()), r * np.sin(a.ravel()), zz.ravel()]) for r in (0.08, 0.086)]
    pts = np.concatenate([floor, *walls])
    scene = SceneModel(pts, np.zeros((0, 3)), PLANE, 0.001)
    got, stats = AntipodalSampler(AntipodalConfig(), GripperConfig()).sample(pts, scene)
    assert stats.rim_candidates > 0 and stats.collision_free > 0
    assert not np.any(_rim_opening(got.widths))
