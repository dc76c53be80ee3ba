"""perception_node parameters: one pure validation function, YAML defaults equal to the code's."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml
from compass_common.ros.params import descriptor
from compass_perception.perception import flatten_node_yaml
from compass_perception.ros.perception_node import (
    PARAMETERS,
    default_parameters,
    validate_parameters,
)

YAML = Path(__file__).resolve().parents[3] / "config" / "perception_node.yaml"


def test_yaml_defaults_equal_code_defaults():
    """config/perception_node.yaml holds exactly the declared parameters with the code's defaults."""
    from_yaml = flatten_node_yaml(yaml.safe_load(YAML.read_text()))
    assert from_yaml == default_parameters()


def test_every_parameter_is_described_and_ranged():
    """Each declared parameter has a description; numbers carry a range, choices a constraint."""
    assert set(PARAMETERS) == set(default_parameters())
    for name, value in default_parameters().items():
        d = descriptor(*PARAMETERS[name], default_parameters()[name])
        assert d.description and d.read_only
        if isinstance(value, int | float) and not isinstance(value, bool):
            assert d.integer_range or d.floating_point_range, name


def test_defaults_validate():
    """The defaults give the geometric + sensor pipeline and the node's own settings."""
    settings = validate_parameters({})
    assert settings.perception.segmenter == "geometric" and settings.use_depth and settings.slop == 0.05


@pytest.mark.parametrize("values, match", [
    ({"slop": -0.1}, "parameter 'slop' must be a number in"),
    ({"segmenter": "yolo"}, "parameter 'segmenter' must be one of"),
    ({"geometric.cluster_eps": 0.0}, "geometric.cluster_eps"),
    ({"outliers.method": "median"}, "outliers.method"),
    ({"use_depth": False}, "needs use_depth true"),
    ({"workspace.z_min": 3.0}, "workspace z_min"),
    ({"bogus": 1}, "unknown parameter 'bogus'"),
    ({"points_per_object": True}, "points_per_object"),
])
def test_bad_values_are_refused_with_the_name(values, match):
    """Out-of-range, unknown or inconsistent values raise ValueError naming the parameter."""
    with pytest.raises(ValueError, match=match):
        validate_parameters(values)


def test_depth_anything_does_not_need_the_depth_topic():
    """RGB-only operation is valid with depth_source depth_anything."""
    settings = validate_parameters({"use_depth": False, "depth_source": "depth_anything"})
    assert settings.perception.depth_source == "depth_anything" and not settings.use_depth
