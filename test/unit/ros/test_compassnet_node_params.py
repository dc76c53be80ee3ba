"""compassnet_node parameters: YAML defaults equal the code defaults; validation names the problem."""

from pathlib import Path

import pytest
import yaml
from compass_perception.ros.compassnet_node import DEFAULTS, PARAMETERS, validate_parameters

CONFIG = Path(__file__).resolve().parents[3] / "config" / "compassnet_node.yaml"


def test_yaml_defaults_match_code():
    """config/compassnet_node.yaml lists exactly the code defaults."""
    params = yaml.safe_load(CONFIG.read_text())["compassnet_node"]["ros__parameters"]
    assert params == DEFAULTS and set(PARAMETERS) == set(DEFAULTS)


@pytest.mark.parametrize(
    ("override", "match"),
    [({"torch_threads": 0}, "torch_threads"), ({"gravity_alignment": "sideways"}, "one of"),
     ({"up_vector": [0.0, 0.0, 0.0]}, "up_vector"), ({"up_vector": [1.0, 2.0]}, "up_vector"),
     ({"abstain_threshold": 2.0}, "abstain_threshold"), ({"bogus": 1}, "unknown parameter 'bogus'")],
)
def test_invalid_parameters(override, match):
    """Out-of-range numbers, unknown choices and malformed vectors are refused with the parameter's name."""
    with pytest.raises(ValueError, match=match):
        validate_parameters(override)
