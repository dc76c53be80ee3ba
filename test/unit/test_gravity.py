"""Gravity alignment: the table normal becomes +z, whatever the camera's tilt."""

import numpy as np
import pytest
from compass_perception.gravity import gravity_align, rotation_to_z, up_from_scene


@pytest.mark.parametrize("up", [(0, -1, 0), (0, -0.7, -0.7), (0.3, -0.5, -0.8), (0, 0, 1), (0, 0, -1)])
def test_rotation_to_z(up):
    """R @ up = +z and R is a proper rotation."""
    r = rotation_to_z(np.array(up, float))
    np.testing.assert_allclose(r @ (np.array(up) / np.linalg.norm(up)), [0, 0, 1], atol=1e-9)
    np.testing.assert_allclose(r @ r.T, np.eye(3), atol=1e-9)
    assert np.linalg.det(r) == pytest.approx(1.0)


def test_up_from_tilted_table_and_alignment():
    """A table seen by a camera tilted 50 degrees: up is the normal towards the camera, box tops end up higher."""
    rng = np.random.default_rng(0)
    tilt = np.radians(50)
    # table frame -> camera frame: camera 0.6 m away, looking down at the table at 50 degrees
    r_cam = np.array([[1, 0, 0], [0, -np.sin(tilt), -np.cos(tilt)], [0, np.cos(tilt), -np.sin(tilt)]])
    table = np.c_[rng.uniform(-0.3, 0.3, (3000, 2)), np.zeros(3000)]
    box = np.c_[rng.uniform(-0.03, 0.03, (500, 2)), rng.uniform(0, 0.1, 500)]
    t = np.array([0, 0, 0.6])
    to_cam = lambda p: p @ r_cam.T + t  # noqa: E731
    up = up_from_scene(to_cam(np.vstack([table, box])))
    np.testing.assert_allclose(up, r_cam @ [0, 0, 1], atol=0.02)
    aligned, source = gravity_align(to_cam(box), to_cam(np.vstack([table, box])))
    assert source == "scene plane"
    heights = aligned[:, 2] - aligned[:, 2].min()
    np.testing.assert_allclose(np.sort(heights)[[0, -1]], [0, box[:, 2].max() - box[:, 2].min()], atol=0.01)


def test_fallback_without_plane():
    """No scene cloud (or too few points): the fixed fallback up vector is used."""
    pts = np.random.default_rng(1).normal(size=(50, 3))
    _, source = gravity_align(pts, None)
    assert source == "fallback"
    assert up_from_scene(pts[:10]) is None
    with pytest.raises(ValueError, match="non-zero"):
        rotation_to_z(np.zeros(3))
