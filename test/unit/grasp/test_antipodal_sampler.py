"""Antipodal sampler on objects of known geometry: every grasp is valid, results are repeatable."""

import numpy as np
import pytest
from compass_grasp.antipodal import AntipodalConfig, estimate_normals
from compass_grasp.planner import GraspConfig, plan_grasps
from compass_grasp.ranking import affordance_at_grasps
from compass_grasp.synthetic import (
    SINGLE_OBJECTS,
    SyntheticScene,
    four_object_scene,
    make_box,
    make_table,
    seen_from,
)
from unit.grasp.grasp_checks import collisions, lowest_corner_height, part_boxes

N = 2048
OBJECTS = SINGLE_OBJECTS


def alone_on_table(name: str) -> SyntheticScene:
    obj = OBJECTS[name]()
    return SyntheticScene([obj], make_table([obj], extent=0.4, spacing=0.01, seed=5))


def check_all_grasps(scene: SyntheticScene, target: int, decision, config: GraspConfig) -> None:
    """The contract every returned grasp must meet, checked by brute force against the true geometry."""
    assert decision.status == "ok", decision.reason
    g = decision.grasps
    assert len(g) >= 1
    obj = scene.objects[target]
    on_target = scene.instance == target
    obstacles = np.concatenate([scene.points[~on_target], scene.table_points])
    assert collisions(g, config.gripper, obj.points, obstacles) == []
    # width limits: the opening fits the gripper, the contacts are at least min_width apart
    contact_dist = np.linalg.norm(g.contacts[:, 1] - g.contacts[:, 0], axis=1)
    assert np.all(g.widths <= config.gripper.max_width + 1e-12)
    assert np.all(contact_dist >= config.gripper.min_width) and np.all(contact_dist <= g.widths)
    # contacts on the true surface (5 mm), on the closing line, symmetric about the grasp centre
    assert np.abs(obj.sdf(g.contacts.reshape(-1, 3))).max() <= 0.005
    np.testing.assert_allclose(g.contacts.mean(axis=1), g.translations, atol=1e-9)
    closing = (g.contacts[:, 1] - g.contacts[:, 0]) / contact_dist[:, None]
    np.testing.assert_allclose(np.abs(np.einsum("ij,ij->i", closing, g.rotations[:, :, 1])), 1.0, atol=1e-9)
    # proper rotations, x = approach, y = closing
    np.testing.assert_allclose(
        np.einsum("gji,gjk->gik", g.rotations, g.rotations), np.tile(np.eye(3), (len(g), 1, 1)), atol=1e-9
    )
    np.testing.assert_allclose(np.linalg.det(g.rotations), 1.0, atol=1e-9)
    # never through the table (z = 0, z up): approach does not point up, no gripper corner under the table
    assert np.all(g.rotations[:, 2, 0] <= 1e-9)
    assert lowest_corner_height(g, config.gripper, np.array([0.0, 0.0, 1.0])).min() >= 0.0
    # scores
    assert np.all((g.grasp_scores >= 0) & (g.grasp_scores <= 1))
    np.testing.assert_allclose(g.scores, g.grasp_scores * g.affordances)
    assert np.all(np.diff(g.scores) <= 0)


@pytest.mark.parametrize("name", list(OBJECTS))
def test_single_object_on_table(name):
    """Box, cylinder, mug, knife alone on a table: collision-free, in limits, on the surface, not through the table."""
    scene = alone_on_table(name)
    aff = np.ones(len(scene.points))
    config = GraspConfig()
    decision = plan_grasps(scene.points, aff, scene.instance, 0, scene.scene_points, config)
    check_all_grasps(scene, 0, decision, config)
    assert decision.support_plane is not None
    np.testing.assert_allclose(decision.support_plane, [0, 0, 1, 0], atol=1e-6)


@pytest.mark.parametrize("target", [0, 1, 2, 3])
def test_each_object_in_clutter(target):
    """Among four objects the neighbours are obstacles too: no grasp touches them."""
    scene = four_object_scene(N, seed=7)
    aff = (scene.instance == target).astype(float)
    config = GraspConfig()
    decision = plan_grasps(scene.points, aff, scene.instance, target, scene.scene_points, config)
    check_all_grasps(scene, target, decision, config)
    assert np.all(decision.grasps.object_ids == target)


def test_knife_is_grasped_by_its_handle_not_its_blade():
    """The 2 mm blade lying on the table cannot be pinched; every grasp on the knife is on the handle."""
    scene = alone_on_table("knife")
    knife = scene.objects[0]
    decision = plan_grasps(scene.points, np.ones(len(scene.points)), scene.instance, 0, scene.scene_points)
    assert decision.status == "ok", decision.reason
    nearest = np.argmin(np.linalg.norm(knife.points[None] - decision.grasps.translations[:, None], axis=2), axis=1)
    assert np.all(knife.parts[nearest] == knife.part_names.index("handle"))


def test_known_plane_without_table_points_still_blocks_the_table():
    """With a given plane and no scene cloud, grasps still stay above the table."""
    scene = alone_on_table("cylinder")
    config = GraspConfig(support_plane=(0.0, 0.0, 1.0, 0.0))
    decision = plan_grasps(scene.points, np.ones(len(scene.points)), scene.instance, 0, None, config)
    check_all_grasps(scene, 0, decision, config)


def test_same_seed_same_grasps_other_seed_other_grasps():
    """Deterministic for a seed."""
    scene = alone_on_table("mug")
    aff = np.ones(len(scene.points))
    runs = [
        plan_grasps(
            scene.points, aff, scene.instance, 0, scene.scene_points, GraspConfig(antipodal=AntipodalConfig(seed=s))
        )
        for s in (3, 3, 4)
    ]
    np.testing.assert_array_equal(runs[0].grasps.translations, runs[1].grasps.translations)
    np.testing.assert_array_equal(runs[0].grasps.scores, runs[1].grasps.scores)
    assert runs[0].grasps.translations.shape != runs[2].grasps.translations.shape or not np.array_equal(
        runs[0].grasps.translations, runs[2].grasps.translations
    )


def test_sampler_affordance_is_the_ranking_definition():
    """The affordance the sampler reports equals ranking.affordance_at_grasps (mean between the fingers)."""
    scene = alone_on_table("mug")
    mug = scene.objects[0]
    aff = np.where(mug.part_mask("handle"), 1.0, 0.2)
    decision = plan_grasps(scene.points, aff, scene.instance, 0, scene.scene_points)
    want, count = affordance_at_grasps(decision.grasps, mug.points, aff, GraspConfig().gripper)
    assert np.all(count > 0)
    np.testing.assert_allclose(decision.grasps.affordances, want)


def test_normals_point_out_of_the_material():
    """Normals agree with the SDF gradient (outwards) on nearly all points, thin walls and handle included."""
    for name in ("box", "mug", "knife"):
        obj = OBJECTS[name]()
        normals = estimate_normals(obj.points, AntipodalConfig())
        eps = 1e-5
        grad = np.stack(
            [(obj.sdf(obj.points + eps * e) - obj.sdf(obj.points - eps * e)) / (2 * eps) for e in np.eye(3)], axis=1
        )
        ok = np.linalg.norm(grad, axis=1) > 0.5  # skip the few points on edges where the gradient is undefined
        agree = np.einsum("ij,ij->i", normals[ok], grad[ok]) > 0
        assert agree.mean() > 0.95, (name, agree.mean())


@pytest.mark.parametrize(("name", "status"), [("box", "no_grasp"), ("knife", "no_grasp"), ("cylinder", "ok")])
def test_single_camera_view_limit(name, status):
    """From one view a box or a knife shows no opposite faces: without completion there is no pair.

    The status says so (no crash, no invented far side); the cylinder's silhouette still gives pairs.
    GraspConfig.complete_to_plane is the remedy (next test).
    """
    camera = np.array([0.45, 0.0, 0.45])
    obj = OBJECTS[name]()
    seen = seen_from(obj, camera)
    config = GraspConfig(antipodal=AntipodalConfig(normal_orientation="camera", camera_position=tuple(camera)))
    d = plan_grasps(seen, np.ones(len(seen)), np.zeros(len(seen), int), 0, make_table([obj], extent=0.4), config)
    assert d.status == status, d.reason
    if status == "no_grasp":
        assert "no antipodal contact pair" in d.reason


def _check_completed_view(obj, seen, table, decision, config, label) -> None:
    """Completed-view grasps against the seen cloud and the table (brute force) and the TRUE hidden shape."""
    assert decision.status == "ok", decision.reason
    assert decision.stats["completed_points"] > 0
    g = decision.grasps
    assert collisions(g, config.gripper, seen, table) == []
    assert np.all(g.widths <= config.gripper.max_width + 1e-12)
    assert np.all(g.rotations[:, 2, 0] <= 1e-9)
    assert lowest_corner_height(g, config.gripper, np.array([0.0, 0.0, 1.0])).min() >= 0.0
    assert np.abs(obj.sdf(g.contacts.reshape(-1, 3))).max() <= 0.005
    allowed = config.completion_spacing / 2 + 0.0005
    if label == "mug":
        # Where the handle meets the body the completion's slab under the handle is a cell off the true
        # junction: benchmarks/bench_completion_views.py measures up to about 6 mm there over 24 views,
        # before and after the wall normals (docs/grasping.md, limits); elsewhere half a cell holds.
        allowed = 1.5 * config.completion_spacing
    for k in range(len(g)):
        for part in ("left", "right", "palm"):
            lo, hi = part_boxes(config.gripper, g.widths[k], g.depths[k])[part]
            axes = [np.linspace(lo[a], hi[a], max(2, int(np.ceil((hi[a] - lo[a]) / 0.002)) + 1)) for a in range(3)]
            grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
            assert obj.sdf(grid @ g.rotations[k].T + g.translations[k]).min() > -allowed, (label, k, part)


def _plan_view(obj, camera):
    seen = seen_from(obj, camera)
    table = make_table([obj], extent=0.4, seed=5)
    config = GraspConfig(
        complete_to_plane=True,
        antipodal=AntipodalConfig(normal_orientation="camera", camera_position=tuple(camera)),
    )
    return seen, table, config, plan_grasps(seen, np.ones(len(seen)), np.zeros(len(seen), int), 0, table, config)


@pytest.mark.parametrize("name", list(OBJECTS))
def test_single_camera_view_with_completion(name):
    """complete_to_plane: every object grasped from one view, and the grasps hold against the TRUE shape.

    Checked against the seen cloud and the table by brute force, and against the exact SDF of the whole
    object (hidden side included): no finger or palm point deeper inside than half the completion cell
    plus 0.5 mm, contacts within 5 mm of the true surface.
    """
    obj = OBJECTS[name]()
    seen, table, config, d = _plan_view(obj, np.array([0.45, 0.0, 0.45]))
    _check_completed_view(obj, seen, table, d, config, name)


@pytest.mark.parametrize("height", [0.008, 0.015])
@pytest.mark.parametrize("camera", [(0.4, 0.0, 0.45), (0.0, -0.4, 0.3)])
def test_flat_bar_seen_from_one_camera_is_grasped_from_above(height, camera):
    """A 12 x 2 cm bar 8 or 15 mm tall lying on the table, seen from one camera, is grasped across its width.

    One view sees its top and one side. The completion's walls carry their footprint normals, so the hidden
    side pairs with the seen one, and a wall level sits near the top, where the finger tips clear the table.
    """
    obj = make_box(2048, size=(0.12, 0.02, height), yaw=0.5, seed=3)
    seen, table, config, d = _plan_view(obj, np.array(camera))
    _check_completed_view(obj, seen, table, d, config, height)
    assert np.all(np.abs(d.grasps.rotations[:, :, 1] @ np.array([0.0, 0.0, 1.0])) < 0.25)  # closing across it


def test_too_low_to_grasp_says_so():
    """A 6 mm tall bar is below what the gripper can close on above the table, and the status says so.

    A contact 5 mm up (plane_clearance 2 mm + min_depth 3 mm) is needed and the walls stop at 4 mm, so
    there is no pair, rather than a grasp through the table.
    """
    _, _, _, d = _plan_view(make_box(2048, size=(0.12, 0.02, 0.006), yaw=0.5, seed=3), np.array([0.4, 0.0, 0.45]))
    assert d.status == "no_grasp" and "no antipodal contact pair" in d.reason
    funnel = d.stats["pair_funnel"]
    assert funnel["antipodal"] > 0 and funnel["above_plane"] == 0, funnel  # opposed faces exist, all too low
    assert "0 with both contacts at least 5 mm above the support plane" in d.reason


def test_centring_term_moves_the_best_grasp_towards_the_centroid():
    """With weight_centre, the best grasp on a long bar lies nearer its middle than without it."""
    bar = make_box(N, size=(0.30, 0.03, 0.03))
    scene = SyntheticScene([bar], make_table([bar], extent=0.5, spacing=0.01, seed=5))
    aff = np.ones(len(scene.points))
    near = []
    for weights in ((0.5, 0.3, 0.2, 0.0), (0.3, 0.2, 0.1, 0.4)):
        cfg = GraspConfig(antipodal=AntipodalConfig(
            weight_antipodal=weights[0], weight_support=weights[1], weight_clearance=weights[2],
            weight_centre=weights[3]))
        decision = plan_grasps(scene.points, aff, scene.instance, 0, scene.scene_points, cfg)
        assert decision.status == "ok", decision.reason
        near.append(float(np.abs(decision.grasps.translations[:5, 0]).mean()))
    assert near[1] < near[0] / 2 and near[1] < 0.05, near  # the bar is 15 cm either side of its centre
    with pytest.raises(ValueError, match="sum to 1"):
        AntipodalConfig(weight_centre=0.2)
