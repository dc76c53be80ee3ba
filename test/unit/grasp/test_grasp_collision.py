"""Collision primitives agree with brute force; support-plane tests."""

import numpy as np
import pytest
from compass_grasp.collision import (
    BELOW_PLANE,
    FREE,
    FROM_BELOW,
    SceneModel,
    box_occupied,
    points_in_boxes,
    widest_free_opening,
)
from compass_grasp.grasp_set import quaternion_to_rotation
from compass_grasp.gripper import GripperConfig
from scipy.spatial import cKDTree


def brute_inside(points, centre, rot, half, inflate=0.0):
    local = (points - centre) @ rot
    return np.all(np.abs(local) <= half + inflate, axis=1)


@pytest.fixture
def cloud():
    rng = np.random.default_rng(0)
    return rng.uniform(-0.1, 0.1, (3000, 3))


def test_points_in_boxes_matches_brute_force(cloud):
    """Every (box, point) pair found equals the brute-force set, with distances to the box."""
    rng = np.random.default_rng(1)
    b = 40
    centres = rng.uniform(-0.08, 0.08, (b, 3))
    rots = quaternion_to_rotation(rng.normal(size=(b, 4)))
    halves = rng.uniform(0.005, 0.04, (b, 3))
    box, pt, local, dist = points_in_boxes(cKDTree(cloud), cloud, centres, rots, halves, inflate=0.01)
    found = set(zip(box.tolist(), pt.tolist(), strict=True))
    expected = {
        (k, int(i)) for k in range(b) for i in np.flatnonzero(brute_inside(cloud, centres[k], rots[k], halves[k], 0.01))
    }
    assert found == expected
    inner = {(k, int(i)) for k in range(b) for i in np.flatnonzero(brute_inside(cloud, centres[k], rots[k], halves[k]))}
    assert {(k, i) for k, i, d in zip(box, pt, dist, strict=True) if d <= 0} == inner
    np.testing.assert_allclose(local, np.einsum("kab,ka->kb", rots[box], cloud[pt] - centres[box]))


@pytest.mark.parametrize("cell", [0.005, 0.02, 0.1])
def test_box_occupied_is_exact_for_any_cell_size(cloud, cell):
    """The cell shortcut gives exactly the brute-force answer, whatever the cell size."""
    rng = np.random.default_rng(2)
    b = 200
    centres = rng.uniform(-0.1, 0.1, (b, 3))
    rots = quaternion_to_rotation(rng.normal(size=(b, 4)))
    half = np.array([0.012, 0.004, 0.02])
    got = box_occupied(cKDTree(cloud), cloud, centres, rots, half, cell)
    want = np.array([brute_inside(cloud, centres[k], rots[k], half).any() for k in range(b)])
    assert 0 < want.sum() < b  # both outcomes occur
    np.testing.assert_array_equal(got, want)


def test_support_plane_rejects_from_below_and_through_the_plane():
    """Approaches pointing up out of the table and grippers dipping under it are rejected."""
    gripper = GripperConfig()
    target = np.array([[0.0, 0.0, 0.05]])
    scene = SceneModel(target, np.zeros((0, 3)), support_plane=np.array([0, 0, 2.0, 0]))  # normalised inside

    def axes(x, y):
        x, y = np.asarray(x, float), np.asarray(y, float)
        return np.stack([x, y, np.cross(x, y)], axis=1)

    down = axes([0, 0, -1], [0, 1, 0])  # top-down
    up = axes([0, 0, 1], [0, 1, 0])  # from below the table
    rots = np.stack([down, up, down])
    trans = np.array([[0, 0, 0.05], [0, 0, 0.05], [0, 0, 0.005]])
    report = scene.check(rots, trans, np.full(3, 0.04), np.full(3, 0.02), gripper)
    np.testing.assert_array_equal(report.code, [FREE, FROM_BELOW, BELOW_PLANE])
    # max_depth keeps the finger tips plane_clearance above the plane
    deepest = scene.max_depth(rots[[0]], trans[[0]], np.array([0.04]), gripper)
    assert deepest[0] == pytest.approx(0.05 - scene.plane_clearance)


def test_support_plane_must_be_valid():
    """A zero normal is a clear error."""
    with pytest.raises(ValueError, match="support_plane"):
        SceneModel(np.zeros((1, 3)), np.zeros((0, 3)), support_plane=np.zeros(4))


def test_widest_free_opening_stops_at_a_neighbour_and_at_the_table():
    """The pre-grasp opening widens to the hand's maximum in free space, and stays clear of a neighbour or the table."""
    grip = GripperConfig()
    def frame(x, y):
        return np.column_stack([x, y, np.cross(x, y)])

    down = frame([0.0, 0.0, -1.0], [0.0, 1.0, 0.0])  # approach straight down, closing along world y
    target = np.array([[0.0, y, z] for y in (-0.01, 0.01) for z in np.linspace(0.005, 0.03, 6)])
    centre, depth = np.array([0.0, 0.0, 0.02]), 0.01
    plane = np.array([0.0, 0.0, 1.0, 0.0])
    free = SceneModel(target, np.zeros((0, 3)), plane, 0.001)
    assert widest_free_opening(free, down, centre, 0.03, depth, grip) == pytest.approx(grip.max_width)
    # a neighbour whose near face stands 3 cm to the side: the finger (1 cm thick) must end before it
    wall = np.array([[x, 0.03 + t, z] for x in np.linspace(-0.02, 0.02, 9) for t in (0.0, 0.01)
                     for z in np.linspace(0.005, 0.06, 12)])
    opening = widest_free_opening(SceneModel(target, wall, plane, 0.001), down, centre, 0.03, depth, grip)
    assert 0.03 <= opening <= 2 * (0.03 - grip.finger_thickness) + 1e-9
    # closing tilted 30 degrees from the table: the -y finger, pushed out further, dips under the table
    tilt = np.radians(30)
    tilted = frame([0.0, np.sin(tilt), -np.cos(tilt)], [0.0, np.cos(tilt), np.sin(tilt)])
    near_table = np.array([0.0, 0.0, 0.016])
    low = SceneModel(near_table[None], np.zeros((0, 3)), plane, 0.001)
    width = 0.02
    assert low.check(tilted[None], near_table[None], np.array([width]), np.array([0.002]), grip).free[0]
    # lowest corner: 16 mm - 1.7 mm (depth) - (w / 2 + 1 cm) sin 30 >= 1 mm  <=>  w <= 3.3 cm
    assert width <= widest_free_opening(low, tilted, near_table, width, 0.002, grip) <= 0.0335
