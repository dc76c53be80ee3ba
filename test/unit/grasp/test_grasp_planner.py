"""plan_grasps: ranking by confidence x affordance, and statuses for abstention, bad and empty input."""

import re

import numpy as np
import pytest
from compass_grasp.antipodal import AntipodalConfig
from compass_grasp.planner import GraspConfig, plan_grasps
from compass_grasp.ranking import affordance_at_grasps
from compass_grasp.synthetic import SyntheticScene, four_object_scene, make_box, make_mug, make_table


@pytest.fixture(scope="module")
def mug_scene() -> SyntheticScene:
    mug = make_mug(2048, yaw=0.5, seed=11)
    return SyntheticScene([mug], make_table([mug], extent=0.4, seed=12))


def handle_share(decision, mug) -> float:
    """Share of the points between the fingers of the chosen grasp that are on the handle."""
    handle = mug.part_mask("handle").astype(float)
    share, count = affordance_at_grasps(decision.best_grasp, mug.points, handle, GraspConfig().gripper)
    assert count[0] > 0
    return float(share[0])


@pytest.mark.parametrize("bias", [0.0, 0.5])
def test_ranking_moves_the_grasp_to_the_afforded_part(mug_scene, bias):
    """Handle afforded -> the chosen grasp holds the handle; body afforded -> it holds the body.

    With bias 0 the candidates do not depend on the affordance (same seed, same set), so the move is
    the ranking's doing alone.
    """
    mug = mug_scene.objects[0]
    config = GraspConfig(antipodal=AntipodalConfig(num_candidates=1000, affordance_bias=bias))
    handle = mug.part_mask("handle")
    on_handle = plan_grasps(
        mug.points, np.where(handle, 1.0, 0.05), mug_scene.instance, 0, mug_scene.scene_points, config
    )
    on_body = plan_grasps(
        mug.points, np.where(handle, 0.05, 1.0), mug_scene.instance, 0, mug_scene.scene_points, config
    )
    assert on_handle.status == on_body.status == "ok", (on_handle.reason, on_body.reason)
    assert handle_share(on_handle, mug) > 0.9
    assert handle_share(on_body, mug) < 0.1
    for d in (on_handle, on_body):
        np.testing.assert_allclose(d.grasps.scores, d.grasps.grasp_scores * d.grasps.affordances)
        assert d.best == 0 and d.grasps.scores[0] == d.grasps.scores.max()


def test_uniform_affordance_picks_by_confidence(mug_scene):
    """With a uniform affordance the order is the confidence order."""
    mug = mug_scene.objects[0]
    d = plan_grasps(mug.points, np.full(len(mug.points), 0.5), mug_scene.instance, 0, mug_scene.scene_points)
    assert d.status == "ok"
    np.testing.assert_allclose(d.grasps.affordances, 0.5)
    assert np.all(np.diff(d.grasps.grasp_scores) <= 1e-12)


def test_confidence_exponent_weighs_how_well_a_grasp_holds(mug_scene):
    """Scores are confidence ** e x affordance, best first; e = 1 is the paper's rule; e outside (0, 10] is refused."""
    mug = mug_scene.objects[0]
    aff = np.where(mug.part_mask("handle"), 1.0, 0.3)
    for e in (1.0, 3.0):
        config = GraspConfig(confidence_exponent=e)
        d = plan_grasps(mug.points, aff, mug_scene.instance, 0, mug_scene.scene_points, config)
        assert d.status == "ok", d.reason
        np.testing.assert_allclose(d.grasps.scores, d.grasps.grasp_scores ** e * d.grasps.affordances)
        assert np.all(np.diff(d.grasps.scores) <= 1e-12)
    for bad in (0.0, -1.0, 11.0):
        with pytest.raises(ValueError, match="confidence_exponent"):
            GraspConfig(confidence_exponent=bad)

def test_target_choice_follows_target_instance():
    """Grasps are on the instance the model selected, never on another."""
    scene = four_object_scene(1024, seed=3)
    aff = np.ones(len(scene.points))
    for target in (1, 2):
        d = plan_grasps(scene.points, aff, scene.instance, target, scene.scene_points)
        assert d.status == "ok" and d.target_instance == target
        dist = np.abs(scene.objects[target].sdf(d.grasps.contacts.reshape(-1, 3)))
        assert dist.max() < 0.005


# --------------------------------------------------------------------------- statuses


def small_scene():
    box = make_box(512, seed=1)
    return box.points, np.zeros(len(box.points), dtype=np.int64)


def test_empty_cloud_is_no_target():
    """An empty cloud is a status, not a crash."""
    d = plan_grasps(np.zeros((0, 3)), np.zeros(0), np.zeros(0, dtype=int), 0, None)
    assert d.status == "no_target" and "empty" in d.reason and d.best is None and len(d.grasps) == 0


def test_all_zero_affordance_is_no_target():
    """An abstaining (all-zero) affordance gives no_target with the numbers in the reason."""
    pts, inst = small_scene()
    d = plan_grasps(pts, np.zeros(len(pts)), inst, 0, None)
    assert d.status == "no_target"
    assert "max affordance on instance 0 is 0.000 < min_affordance 0.050" in d.reason


def test_negative_target_is_no_target():
    """target_instance -1 means the model abstained."""
    pts, inst = small_scene()
    d = plan_grasps(pts, np.ones(len(pts)), inst, -1, None)
    assert d.status == "no_target" and "abstained" in d.reason


def test_missing_target_is_no_target():
    """A target id with no points names the ids that are present."""
    pts, inst = small_scene()
    d = plan_grasps(pts, np.ones(len(pts)), inst, 5, None)
    assert d.status == "no_target" and "instance 5 has no points" in d.reason and "present: 0" in d.reason


def test_nan_points_are_dropped_and_counted():
    """Some NaN rows: dropped, counted in the reason, grasps still found; all NaN: no_target."""
    pts, inst = small_scene()
    pts = pts.copy()
    aff = np.ones(len(pts))
    pts[:10] = np.nan
    aff[10:15] = np.nan
    d = plan_grasps(pts, aff, inst, 0, np.full((5, 3), np.nan))
    assert d.status == "ok" and "15 non-finite points dropped" in d.reason
    assert np.isfinite(d.grasps.translations).all()
    d = plan_grasps(np.full((20, 3), np.nan), np.ones(20), np.zeros(20, dtype=int), 0, None)
    assert d.status == "no_target" and "all 20 points are non-finite" in d.reason


def test_too_wide_object_is_no_grasp():
    """A 15 cm cube has no contact pair within 7 cm: no_grasp, and the funnel says which test removed them."""
    cube = make_box(1024, size=(0.15, 0.15, 0.15), seed=2)
    d = plan_grasps(cube.points, np.ones(len(cube.points)), np.zeros(len(cube.points), dtype=int), 0, None)
    assert d.status == "no_grasp" and "no antipodal contact pair" in d.reason
    m = re.search(r"of (\d+) anchor points (\d+) have a point within the gripper's 7\.0 cm contact width, "
                  r"(\d+) an opposed one", d.reason)
    assert m and int(m.group(1)) > 0 and int(m.group(3)) == 0, d.reason  # near points exist, none opposed
    assert "support plane" not in d.reason  # no plane given, so no height test
    assert "narrowest" not in d.reason  # without a plane nothing says which way is horizontal


def test_too_wide_object_on_a_table_says_how_wide():
    """With the support plane known, the reason gives the object's narrowest horizontal extent against the hand."""
    cube = make_box(1024, size=(0.15, 0.10, 0.05), seed=2)
    pts = cube.points - [0.0, 0.0, cube.points[:, 2].min()]  # resting on z = 0
    config = GraspConfig(support_plane=(0.0, 0.0, 1.0, 0.0))
    d = plan_grasps(pts, np.ones(len(pts)), np.zeros(len(pts), dtype=int), 0, None, config)
    assert d.status == "no_grasp"
    m = re.search(r"the object is (\d+\.\d) cm across at its narrowest horizontal extent seen, wider than the "
                  r"gripper's 7\.0 cm contact width", d.reason)
    assert m and 9.0 <= float(m.group(1)) <= 10.0, d.reason  # the 10 cm side, not the 5 cm height


def test_caged_object_is_no_grasp_with_counts():
    """An object inside a dense cage of obstacle points: every candidate collides, the reason counts them."""
    pts, inst = small_scene()
    rng = np.random.default_rng(0)
    cage = rng.uniform(-0.12, 0.12, (20000, 3))
    cage = cage[np.max(np.abs(cage - [0, 0, 0.04]) / [0.04, 0.04, 0.06], axis=1) > 1.0]  # outside a slightly bigger box
    d = plan_grasps(pts, np.ones(len(pts)), inst, 0, cage, GraspConfig(estimate_support_plane=False))
    assert d.status == "no_grasp"
    assert "collision-free" in d.reason and "collides with the scene" in d.reason


def test_blocked_afforded_part_falls_back_to_anchors_over_the_whole_object():
    """The afforded top of a box sits in a sleeve of obstacle points: every affordance-biased candidate collides.

    One more round with anchors spread over the object finds the free lower half; the reason says so.
    """
    box = make_box(1024, size=(0.05, 0.05, 0.08), seed=2)
    pts = box.points
    rng = np.random.default_rng(0)
    sleeve = rng.uniform([-0.06, -0.06, 0.05], [0.06, 0.06, 0.11], (30000, 3))
    sleeve = sleeve[np.max(np.abs(sleeve[:, :2]) / 0.035, axis=1) > 1.0]
    aff = np.where(pts[:, 2] > 0.045, 1.0, 0.2)
    config = GraspConfig(estimate_support_plane=False, antipodal=AntipodalConfig(num_candidates=200))
    d = plan_grasps(pts, aff, np.zeros(len(pts), dtype=int), 0, sleeve, config)
    assert d.stats["biased_round"]["candidates"] > 0 and d.stats["biased_round"]["collision_free"] == 0
    assert d.status == "ok" and "anchors spread over the whole object" in d.reason
    assert d.grasps.translations[0][2] < 0.045 and d.grasps.affordances[0] == pytest.approx(0.2)


def test_too_few_target_points_is_no_grasp():
    """Fewer points than min_target_points: no_grasp."""
    pts, inst = small_scene()
    d = plan_grasps(pts[:5], np.ones(5), inst[:5], 0, None)
    assert d.status == "no_grasp" and "only 5 points" in d.reason


@pytest.mark.parametrize(
    ("args", "match"),
    [
        ((np.zeros((4, 2)), np.zeros(4), np.zeros(4, dtype=int)), "points must have shape"),
        ((np.zeros((4, 3)), np.zeros(3), np.zeros(4, dtype=int)), "affordance must have shape"),
        ((np.zeros((4, 3)), np.zeros(4), np.zeros(5, dtype=int)), "instance must have shape"),
        ((np.zeros((4, 3)), np.full(4, 2.0), np.zeros(4, dtype=int)), "affordance must lie in"),
        ((np.zeros((4, 3)), np.zeros(4), np.full(4, 0.5)), "instance ids must be integers"),
    ],
)
def test_malformed_input_raises_value_error(args, match):
    """Wrong shapes and values are ValueErrors that name the problem."""
    with pytest.raises(ValueError, match=match):
        plan_grasps(*args, 0, None)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"backend": "magic"}, "backend must be one of"),
        ({"min_affordance": 1.5}, "min_affordance"),
        ({"support_plane": (0, 0, 0, 1)}, "support_plane"),
        ({"antipodal": None}, None),
    ],
)
def test_config_validation(kwargs, match):
    """GraspConfig rejects impossible settings with the field's name."""
    if match is None:
        with pytest.raises(ValueError, match="friction_coef"):
            AntipodalConfig(friction_coef=0)
        return
    with pytest.raises(ValueError, match=match):
        GraspConfig(**kwargs)
