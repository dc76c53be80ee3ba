"""grasp_node parameters: one pure validation function, YAML defaults equal to the code's, messages built right."""

from pathlib import Path

import numpy as np
import pytest
import yaml
from compass_common.ros.params import descriptor
from compass_grasp.config import config_from_flat, config_to_flat
from compass_grasp.planner import GraspConfig, plan_grasps
from compass_grasp.ros.grasp_node import (
    COMPLETION_MARKER_POINTS,
    PARAMETERS,
    candidates_of,
    default_parameters,
    markers_of,
    result_of,
    validate_parameters,
)
from compass_grasp.synthetic import make_cylinder
from std_msgs.msg import Header

from compass_msgs.msg import GraspResult

YAML = Path(__file__).resolve().parents[3] / "config" / "grasp_node.yaml"


def flatten(tree: dict, prefix: str = "") -> dict:
    out = {}
    for key, value in tree.items():
        if isinstance(value, dict):
            out.update(flatten(value, f"{prefix}{key}."))
        else:
            out[f"{prefix}{key}"] = value
    return out


def test_yaml_defaults_equal_code_defaults():
    """config/grasp_node.yaml holds exactly the declared parameters with the code's defaults (and types)."""
    from_yaml = flatten(yaml.safe_load(YAML.read_text())["grasp_node"]["ros__parameters"])
    defaults = default_parameters()
    assert from_yaml == defaults
    assert {k: type(v) for k, v in from_yaml.items()} == {k: type(v) for k, v in defaults.items()}


def test_every_parameter_is_described_and_ranged():
    """Each parameter has a description; numbers carry a range, choices and lists a constraint."""
    assert set(PARAMETERS) == set(default_parameters())
    for name, value in default_parameters().items():
        d = descriptor(*PARAMETERS[name], value)
        assert d.description and d.read_only
        if isinstance(value, int | float) and not isinstance(value, bool):
            assert d.integer_range or d.floating_point_range, name
        if isinstance(value, list):
            assert d.additional_constraints, name


def test_flat_round_trip():
    """Flat settings -> GraspConfig -> flat settings is the identity; the defaults are GraspConfig()."""
    assert config_from_flat(config_to_flat()) == GraspConfig()
    flat = config_to_flat()
    flat["gripper.max_width"] = 0.1
    flat["antipodal.depths"] = [0.01, 0.02]
    flat["support_plane"] = [0.0, 0.0, 1.0, -0.7]
    cfg = config_from_flat(flat)
    assert cfg.gripper.max_width == 0.1 and cfg.antipodal.depths == (0.01, 0.02)
    assert cfg.support_plane == (0.0, 0.0, 1.0, -0.7)
    assert config_to_flat(cfg) == flat


def test_defaults_validate():
    """Defaults: antipodal backend, identity output transform."""
    s = validate_parameters({})
    assert s.grasp.backend == "antipodal" and s.output_frame == ""
    np.testing.assert_allclose(s.output_rotation, np.eye(3))


@pytest.mark.parametrize(
    ("values", "match"),
    [
        ({"backend": "dexnet"}, "parameter 'backend' must be one of"),
        ({"gripper.max_width": -1.0}, "gripper.max_width"),
        ({"gripper.palm_width": 0.05}, "palm_width"),
        ({"antipodal.depths": [0.01, 0.5]}, "antipodal.depths"),
        ({"antipodal.weight_support": 0.9}, "weights must be >= 0 and sum to 1"),
        ({"output_from_input": [0.0, 0.0, 0.0]}, "7 numbers"),
        ({"output_from_input": [0.0] * 7}, "zero quaternion"),
        ({"use_tf": True}, "use_tf needs output_frame"),
        ({"support_plane": [0.0, 1.0]}, "support_plane must have 4 numbers"),
        ({"bogus": 1}, "unknown parameter 'bogus'"),
        ({"max_grasps": True}, "max_grasps"),
    ],
)
def test_bad_values_are_refused_with_the_name(values, match):
    """Out-of-range, unknown or inconsistent values raise ValueError naming the parameter."""
    with pytest.raises(ValueError, match=match):
        validate_parameters(values)


def test_static_transform_parameter():
    """output_from_input gives the rotation and translation applied to the poses."""
    s = validate_parameters({"output_frame": "base", "output_from_input": [1.0, 2.0, 3.0, 0.0, 0.0, 1.0, 0.0]})
    np.testing.assert_allclose(s.output_rotation, np.diag([-1.0, -1.0, 1.0]), atol=1e-12)
    np.testing.assert_allclose(s.output_translation, [1, 2, 3])


def test_messages_from_a_decision():
    """Candidates keep the order and numbers; the result carries status, label and the best grasp; markers 3/grasp."""
    cyl = make_cylinder(1024, seed=1)
    d = plan_grasps(cyl.points, np.ones(len(cyl.points)), np.full(len(cyl.points), 4), 4, None)
    assert d.status == "ok"
    header = Header(frame_id="camera_color_optical_frame")
    cands = candidates_of(d.grasps)
    assert [c.score for c in cands] == pytest.approx(d.grasps.scores.tolist())
    assert cands[0].pose.position.x == pytest.approx(d.grasps.translations[0, 0])
    res = result_of(header, "hold it", d, {4: "can"})
    assert res.status == GraspResult.OK and res.has_grasp and res.target_label == "can" and res.target_instance == 4
    assert res.grasp.score == pytest.approx(d.grasps.scores[0])
    markers = markers_of(header, d.grasps, GraspConfig(), top_k=3)
    assert len(markers.markers) == 1 + 3 * min(3, len(d.grasps))
    assert all(m.header.frame_id == header.frame_id for m in markers.markers)
    none = plan_grasps(cyl.points, np.zeros(len(cyl.points)), np.full(len(cyl.points), 4), 4, None)
    res = result_of(header, "play music", none, {4: "can"})
    assert res.status == GraspResult.NO_TARGET and not res.has_grasp and res.target_instance == -1
    err = result_of(header, "x", None, {}, error="boom")
    assert err.status == GraspResult.ERROR and err.reason == "boom"


def test_completion_walls_are_drawn_with_the_grasps():
    """A single view planned with complete_to_plane keeps its walls in the decision; markers_of draws them."""
    from compass_grasp.antipodal import AntipodalConfig
    from compass_grasp.synthetic import SINGLE_OBJECTS, make_table, seen_from

    camera = np.array([0.45, 0.0, 0.45])
    box = SINGLE_OBJECTS["box"]()
    seen = seen_from(box, camera)
    config = GraspConfig(complete_to_plane=True,
                         antipodal=AntipodalConfig(normal_orientation="camera", camera_position=tuple(camera)))
    d = plan_grasps(seen, np.ones(len(seen)), np.zeros(len(seen), int), 0, make_table([box], 0.4, seed=5), config)
    assert d.status == "ok" and len(d.completion) == d.stats["completed_points"] > 0
    header = Header(frame_id="camera_color_optical_frame")
    walls = [m for m in markers_of(header, d.grasps, config, top_k=2, completion=d.completion).markers
             if m.ns == "completion"]
    assert len(walls) == 1 and walls[0].type == walls[0].POINTS
    assert len(walls[0].points) == min(len(d.completion), COMPLETION_MARKER_POINTS)
    assert walls[0].points[0].x == pytest.approx(d.completion[0, 0])
    many = markers_of(header, d.grasps, config, 2, np.random.default_rng(0).uniform(size=(4001, 3)))
    assert 1000 < len([m for m in many.markers if m.ns == "completion"][0].points) <= COMPLETION_MARKER_POINTS
    plain = plan_grasps(seen, np.ones(len(seen)), np.zeros(len(seen), int), 0, None)  # no completion
    assert plain.completion.shape == (0, 3)
    assert not [m for m in markers_of(header, plain.grasps, config, 2, plain.completion).markers
                if m.ns == "completion"]
