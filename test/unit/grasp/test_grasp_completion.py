"""extrude_to_plane: walls along the footprint boundary, from the table to the seen height."""

import numpy as np
from compass_grasp.completion import extrude_to_plane


def test_top_face_becomes_a_box_outline():
    """Only the top of a 6 x 4 x 5 cm box is seen: walls appear on the outline, none inside, up to 5 cm."""
    rng = np.random.default_rng(0)
    top = np.stack([rng.uniform(-0.03, 0.03, 3000), rng.uniform(-0.02, 0.02, 3000), np.full(3000, 0.05)], axis=1)
    walls, source = extrude_to_plane(top, np.array([0.0, 0.0, 1.0, 0.0]), spacing=0.004)
    assert len(walls) > 100 and source.shape == (len(walls),) and source.max() < len(top)
    assert walls[:, 2].min() > 0 and walls[:, 2].max() < 0.05
    # every wall point lies within one cell of the outline, never in the middle of the footprint
    to_edge = np.minimum(0.03 - np.abs(walls[:, 0]), 0.02 - np.abs(walls[:, 1]))
    assert np.all(to_edge < 0.004 + 1e-9) and np.all(to_edge > -0.004 - 1e-9)
    # all four sides get a wall
    for axis, half in ((0, 0.03), (1, 0.02)):
        assert np.any(walls[:, axis] > half - 0.004) and np.any(walls[:, axis] < -half + 0.004)


def test_tilted_plane_and_empty_input():
    """The walls follow the plane's normal; an empty cloud gives nothing."""
    normal = np.array([0.0, 0.6, 0.8])
    rng = np.random.default_rng(1)
    u, v = rng.uniform(-0.02, 0.02, (2, 2000))
    e1, e2 = np.array([1.0, 0.0, 0.0]), np.cross(normal, [1.0, 0.0, 0.0])
    top = u[:, None] * e1 + v[:, None] * e2 + 0.03 * normal
    walls, _ = extrude_to_plane(top, np.concatenate([normal, [0.0]]), spacing=0.004)
    heights = walls @ normal
    assert len(walls) > 0 and heights.min() > 0 and heights.max() < 0.03
    empty, src = extrude_to_plane(np.zeros((0, 3)), np.array([0.0, 0.0, 1.0, 0.0]))
    assert empty.shape == (0, 3) and src.shape == (0,)
