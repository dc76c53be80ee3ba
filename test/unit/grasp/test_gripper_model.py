"""GripperConfig: validation with messages, Franka defaults and the part boxes."""

import numpy as np
import pytest
from compass_grasp.gripper import GripperConfig


def test_franka_defaults():
    """Defaults follow the Franka Hand: 8 cm opening."""
    g = GripperConfig()
    assert g.max_width == pytest.approx(0.08)
    assert g.max_contact_width == pytest.approx(g.max_width - g.width_margin)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"max_width": 0.0}, "max_width must be > 0"),
        ({"finger_length": -0.01}, "finger_length must be > 0"),
        ({"min_width": 0.08}, "min_width \\+ width_margin"),
        ({"palm_width": 0.05}, "palm_width"),
        ({"width_margin": float("nan")}, "must be finite"),
    ],
)
def test_invalid_dimensions_are_rejected(kwargs, match):
    """Impossible grippers raise ValueError saying which field to fix."""
    with pytest.raises(ValueError, match=match):
        GripperConfig(**kwargs)


def test_boxes_place_fingers_at_the_opening_and_tips_at_depth():
    """Inner finger faces at +-width/2, finger tips at x = depth, palm behind the fingers."""
    g = GripperConfig()
    c, h = g.boxes(np.array([0.04, 0.06]), np.array([0.01, 0.02]))
    assert c.shape == h.shape == (2, 4, 3)
    np.testing.assert_allclose(c[:, 0, 1] - h[:, 0, 1], [0.02, 0.03])  # left inner face
    np.testing.assert_allclose(c[:, 1, 1] + h[:, 1, 1], [-0.02, -0.03])  # right inner face
    np.testing.assert_allclose(c[:, 0, 0] + h[:, 0, 0], [0.01, 0.02])  # tips
    np.testing.assert_allclose(c[:, 2, 0] + h[:, 2, 0], np.array([0.01, 0.02]) - g.finger_length)  # palm front
    np.testing.assert_allclose(h[:, 3, 1], [0.02, 0.03])  # closing region spans the opening
