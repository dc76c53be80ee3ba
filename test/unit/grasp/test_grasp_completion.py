"""extrude_to_plane: walls along the footprint boundary down to the table, and how the sampler uses them."""

import numpy as np
import pytest
from compass_grasp.antipodal import AntipodalSampler
from compass_grasp.collision import SceneModel
from compass_grasp.completion import extrude_to_plane


def test_top_face_becomes_a_box_outline():
    """Only the top of a 6 x 4 x 5 cm box is seen: walls appear on the outline, none inside, up to 5 cm."""
    rng = np.random.default_rng(0)
    top = np.stack([rng.uniform(-0.03, 0.03, 3000), rng.uniform(-0.02, 0.02, 3000), np.full(3000, 0.05)], axis=1)
    walls, source, _, _ = extrude_to_plane(top, np.array([0.0, 0.0, 1.0, 0.0]), spacing=0.004)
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
    walls, _, _, _ = extrude_to_plane(top, np.concatenate([normal, [0.0]]), spacing=0.004)
    heights = walls @ normal
    assert len(walls) > 0 and heights.min() > 0 and heights.max() < 0.03
    empty, src, nrm, _ = extrude_to_plane(np.zeros((0, 3)), np.array([0.0, 0.0, 1.0, 0.0]))
    assert empty.shape == (0, 3) and src.shape == (0,) and nrm.shape == (0, 3)


def test_wall_normals_point_out_of_the_footprint_along_the_table():
    rng = np.random.default_rng(2)
    top = np.stack([rng.uniform(-0.03, 0.03, 3000), rng.uniform(-0.02, 0.02, 3000), np.full(3000, 0.05)], axis=1)
    walls, _, normals, _ = extrude_to_plane(top, np.array([0.0, 0.0, 1.0, 0.0]), spacing=0.004)
    ok = np.isfinite(normals).all(axis=1)
    assert ok.mean() > 0.95
    np.testing.assert_allclose(np.linalg.norm(normals[ok], axis=1), 1.0, atol=1e-9)
    assert np.abs(normals[ok, 2]).max() < 1e-9  # parallel to the table
    assert np.all(np.einsum("ij,ij->i", normals[ok], walls[ok]) > 0)  # away from the box's axis
    # on the long sides (away from the corners) the normal is the side's own
    side = ok & (np.abs(walls[:, 1]) > 0.018) & (np.abs(walls[:, 0]) < 0.02)
    assert side.sum() > 20 and np.all(np.abs(normals[side, 1]) > 0.95)


def test_levels_reach_from_near_the_top_to_near_the_table():
    """Wall levels run from half a cell under the top to half a cell above the table, at most a cell apart.

    A 7 mm tall object so keeps a level 2 mm under its top, a contact the fingers can reach above the table.
    """
    rng = np.random.default_rng(3)
    for height in (0.007, 0.05):
        top = np.stack([rng.uniform(-0.03, 0.03, 3000), rng.uniform(-0.01, 0.01, 3000), np.full(3000, height)], axis=1)
        walls, _, _, _ = extrude_to_plane(top, np.array([0.0, 0.0, 1.0, 0.0]), spacing=0.004)
        levels = np.unique(walls[:, 2].round(6))
        assert abs(levels.max() - (height - 0.002)) < 1e-6 and abs(levels.min() - 0.002) < 1e-6
        assert np.diff(levels).max() <= 0.004 + 1e-9


def test_gaps_in_the_seen_top_get_no_walls():
    """A sparse top leaves empty cells inside the footprint; they are not holes through the object."""
    rng = np.random.default_rng(4)
    top = np.stack([rng.uniform(-0.03, 0.03, 3000), rng.uniform(-0.02, 0.02, 3000), np.full(3000, 0.05)], axis=1)
    top = top[np.linalg.norm(top[:, :2], axis=1) > 0.008]  # a 16 mm empty patch in the middle
    walls, _, _, _ = extrude_to_plane(top, np.array([0.0, 0.0, 1.0, 0.0]), spacing=0.004)
    to_edge = np.minimum(0.03 - np.abs(walls[:, 0]), 0.02 - np.abs(walls[:, 1]))
    assert len(walls) > 100 and np.all(to_edge < 0.004 + 1e-9)


def _view(camera: np.ndarray, solid: bool):
    """A 4 x 4 cm top 5 cm over the table (a box when solid, else a floating slab) and the table the camera sees."""
    rng = np.random.default_rng(5)
    top = np.stack([rng.uniform(-0.02, 0.02, 2000), rng.uniform(-0.02, 0.02, 2000), np.full(2000, 0.05)], axis=1)
    g = np.arange(-0.06, 0.06, 0.001)  # as dense as a depth image's pixels at this range
    table = np.stack([*np.meshgrid(g, g), np.zeros((len(g), len(g)))], axis=-1).reshape(-1, 3)
    steps = np.linspace(0.0, 1.0, 200)[None, :, None]
    ray = table[:, None, :] + steps * (camera - table)[:, None, :]  # table point -> camera
    inside = (np.abs(ray[..., :2]) < 0.02).all(axis=-1)
    inside &= (ray[..., 2] < 0.05) if solid else (np.abs(ray[..., 2] - 0.05) < 0.001)
    return top, table[~inside.any(axis=1)]


def test_walls_the_camera_saw_past_are_left_out():
    """Walls the camera saw past go; walls hidden behind the object stay.

    Under a floating slab the camera sees the table, so the walls there go. Behind a box it sees nothing,
    so the box's hidden far side keeps its walls. Without a camera nothing is carved.
    """
    camera = np.array([0.3, 0.0, 0.3])
    plane = np.array([0.0, 0.0, 1.0, 0.0])
    for solid in (False, True):
        top, table = _view(camera, solid)
        every = extrude_to_plane(top, plane, 0.004).points
        kept = extrude_to_plane(top, plane, 0.004, camera, np.concatenate([top, table])).points
        near, far = every[:, 0] > 0.018, every[:, 0] < -0.018
        assert near.sum() > 50 and far.sum() > 50
        if solid:  # nothing is seen behind the far side: the box hides it
            assert (kept[:, 0] < -0.018).sum() >= 0.95 * far.sum()
        else:
            assert (kept[:, 0] > 0.018).sum() < 0.25 * near.sum()  # those half a cell under the slab stay
            assert len(kept) < 0.5 * len(every)


def test_deep_walls_pair_only_with_seen_points():
    """Two facing walls 4 cm under the seen top (lone) give no antipodal pair; marked as not lone, they do."""
    x, z = np.meshgrid(np.linspace(-0.02, 0.02, 11), np.linspace(0.02, 0.06, 11))
    side = np.stack([x.ravel(), np.full(x.size, 0.01), z.ravel()], axis=1)
    points = np.concatenate([side, side * [1.0, -1.0, 1.0]])
    normals = np.concatenate([np.tile([0.0, 1.0, 0.0], (len(side), 1)), np.tile([0.0, -1.0, 0.0], (len(side), 1))])
    scene = SceneModel(points, np.zeros((0, 3)), np.array([0.0, 0.0, 1.0, 0.0]))
    sampler = AntipodalSampler()
    _, free = sampler.sample(points, scene, known_normals=normals, lone=np.zeros(len(points), bool))
    _, lone = sampler.sample(points, scene, known_normals=normals, lone=np.ones(len(points), bool))
    assert free.antipodal_pairs > 0 and lone.antipodal_pairs == 0


def test_sampler_rejects_misshapen_wall_inputs():
    points = np.random.default_rng(6).uniform(-0.02, 0.02, (50, 3))
    scene = SceneModel(points, np.zeros((0, 3)))
    with pytest.raises(ValueError, match="known_normals"):
        AntipodalSampler().sample(points, scene, known_normals=np.zeros((49, 3)))
    with pytest.raises(ValueError, match="lone"):
        AntipodalSampler().sample(points, scene, known_normals=np.full((50, 3), np.nan), lone=np.zeros(3, bool))
    AntipodalSampler().sample(points, scene, lone=np.ones(50, bool))  # no known normals: no walls, no error
