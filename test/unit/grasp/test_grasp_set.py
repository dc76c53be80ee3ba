"""GraspSet: construction, indexing, sorting, NMS, rigid transforms and quaternions."""

import numpy as np
import pytest
from compass_grasp.grasp_set import GraspSet, quaternion_to_rotation, rotation_to_quaternion


def random_rotations(n: int, seed: int = 0) -> np.ndarray:
    q = np.random.default_rng(seed).normal(size=(n, 4))
    return quaternion_to_rotation(q)


def make_set(n: int = 5, seed: int = 0) -> GraspSet:
    rng = np.random.default_rng(seed)
    return GraspSet.create(
        rotations=random_rotations(n, seed),
        translations=rng.uniform(-0.2, 0.2, (n, 3)),
        widths=rng.uniform(0.01, 0.08, n),
        heights=0.02,
        depths=0.01,
        grasp_scores=rng.uniform(0, 1, n),
        affordances=rng.uniform(0, 1, n),
        object_ids=3,
    )


def test_create_defaults_score_to_confidence_times_affordance():
    """Without explicit scores, score = grasp_score x affordance; scalars broadcast."""
    g = make_set()
    np.testing.assert_allclose(g.scores, g.grasp_scores * g.affordances)
    assert g.heights.shape == (5,) and np.all(g.object_ids == 3)
    assert np.isnan(g.contacts).all() and g.contacts.shape == (5, 2, 3)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"rotations": np.zeros((2, 3))}, "rotations must be"),
        ({"translations": np.zeros((3, 3))}, "translations must be"),
        ({"widths": np.zeros(3)}, "widths must be"),
        ({"object_ids": np.zeros(4)}, "object_ids must be"),
    ],
)
def test_create_rejects_bad_shapes(kwargs, match):
    """Mismatched shapes raise ValueError naming the array."""
    args = {
        "rotations": np.tile(np.eye(3), (2, 1, 1)),
        "translations": np.zeros((2, 3)),
        "widths": 0.05,
        "heights": 0.02,
        "depths": 0.01,
    }
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        GraspSet.create(**args)


def test_indexing_concatenate_and_sort():
    """Index by int/mask/array, concatenate in order, sort by descending score (stable)."""
    g = make_set(6)
    assert len(g[2]) == 1 and g[2].scores[0] == g.scores[2]
    assert len(g[g.scores > 0.5]) == int((g.scores > 0.5).sum())
    both = GraspSet.concatenate([g[:2], g[2:]])
    np.testing.assert_array_equal(both.translations, g.translations)
    s = g.sort_by_score()
    assert np.all(np.diff(s.scores) <= 0)
    assert len(GraspSet.concatenate([])) == 0 and len(GraspSet.empty()) == 0


def test_quaternion_round_trip_and_known_values():
    """Quaternions (xyzw, w >= 0) reproduce the rotations; a 90 deg turn about z has the textbook value."""
    rot = random_rotations(200, seed=1)
    q = rotation_to_quaternion(rot)
    assert np.all(q[:, 3] >= 0)
    np.testing.assert_allclose(np.linalg.norm(q, axis=1), 1.0, atol=1e-12)
    np.testing.assert_allclose(quaternion_to_rotation(q), rot, atol=1e-10)
    rz = np.array([[[0.0, -1, 0], [1, 0, 0], [0, 0, 1]]])
    np.testing.assert_allclose(rotation_to_quaternion(rz)[0], [0, 0, np.sqrt(0.5), np.sqrt(0.5)], atol=1e-12)
    # A half turn about x has w = 0: the branch without the trace.
    rx = np.diag([1.0, -1.0, -1.0])[None]
    np.testing.assert_allclose(np.abs(rotation_to_quaternion(rx)[0]), [1, 0, 0, 0], atol=1e-12)


def test_to_poses_layout():
    """Poses are x, y, z then the quaternion."""
    g = make_set(3)
    poses = g.to_poses()
    np.testing.assert_allclose(poses[:, :3], g.translations)
    np.testing.assert_allclose(quaternion_to_rotation(poses[:, 3:]), g.rotations, atol=1e-10)


def test_transformed_moves_everything_rigidly():
    """A rigid transform maps centres, axes and contacts and keeps widths and scores."""
    g = make_set(4)
    g.contacts = g.translations[:, None, :] + np.stack([-g.rotations[:, :, 1], g.rotations[:, :, 1]], 1) * 0.01
    rot = random_rotations(1, seed=9)[0]
    trans = np.array([0.1, -0.2, 0.5])
    h = g.transformed(rot, trans)
    np.testing.assert_allclose(h.translations, g.translations @ rot.T + trans)
    np.testing.assert_allclose(h.rotations, rot @ g.rotations)
    np.testing.assert_allclose(h.contacts[:, 1] - h.translations, (rot @ g.rotations[:, :, 1].T).T * 0.01, atol=1e-12)
    np.testing.assert_array_equal(h.widths, g.widths)
    back = h.transformed(rot.T, -rot.T @ trans)
    np.testing.assert_allclose(back.translations, g.translations, atol=1e-12)
    with pytest.raises(ValueError, match="rotation"):
        g.transformed(np.diag([1.0, 1.0, -1.0]), trans)


def test_nms_suppresses_near_duplicates_only():
    """NMS keeps the best of grasps that are close in both position and angle, including the flipped twin."""
    base = random_rotations(1, seed=3)[0]
    flipped = base @ np.diag([1.0, -1.0, -1.0])  # same parallel-jaw grasp, fingers swapped
    turned = base @ quaternion_to_rotation(np.array([[0, 0, np.sin(np.pi / 4), np.cos(np.pi / 4)]]))[0]
    rotations = np.stack([base, base, flipped, turned, base])
    translations = np.array([[0, 0, 0], [0.005, 0, 0], [0, 0.004, 0], [0, 0, 0.003], [0.05, 0, 0]], dtype=float)
    scores = np.array([0.5, 0.9, 0.7, 0.6, 0.1])
    g = GraspSet.create(rotations, translations, 0.05, 0.02, 0.01, grasp_scores=scores)
    kept = g.nms(translation_thresh=0.02, rotation_thresh_deg=30)
    # 0.9 survives and removes 0.5 (same pose) and 0.7 (flipped); 0.6 is turned 90 deg; 0.1 is 5 cm away.
    np.testing.assert_allclose(kept.scores, [0.9, 0.6, 0.1])
    assert len(g.nms(0.0, 0.0)) == 5
