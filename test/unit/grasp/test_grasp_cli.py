"""compass-grasp-plan: the planner on files with the node's parameter file."""

import json
from pathlib import Path

import numpy as np
from compass_grasp.cli import load_settings, main
from compass_grasp.synthetic import make_cylinder

YAML = Path(__file__).resolve().parents[3] / "config" / "grasp_node.yaml"


def test_node_parameter_file_gives_the_defaults():
    """The node's YAML read by the CLI equals GraspConfig's defaults (node-only keys ignored)."""
    from compass_grasp.config import config_from_flat
    from compass_grasp.planner import GraspConfig

    assert config_from_flat(load_settings(str(YAML), [])) == GraspConfig()
    assert config_from_flat(load_settings(None, ["gripper.max_width=0.1"])).gripper.max_width == 0.1


def test_plan_on_a_file_with_json_and_output(tmp_path, capsys):
    """An npz in, JSON out with status and poses, the ranked grasps written back."""
    cyl = make_cylinder(1024, seed=3)
    src = tmp_path / "cloud.npz"
    np.savez(src, points=cyl.points, affordance=np.ones(1024), instance=np.zeros(1024, int), target_instance=0)
    out = tmp_path / "grasps.npz"
    assert main(["--input", str(src), "--params-file", str(YAML), "--json", "--output", str(out), "--top-k", "3"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["status"] == "ok" and len(report["grasps"]) == 3
    assert report["grasps"][0]["score"] >= report["grasps"][1]["score"]
    with np.load(out) as g:
        assert g["rotations"].shape[1:] == (3, 3)
        np.testing.assert_allclose(g["translations"][0], report["grasps"][0]["pose"][:3])


def test_abstention_and_bad_input(tmp_path, capsys):
    """--target -1 gives no_target; a file without arrays is exit 2 with the missing name."""
    cyl = make_cylinder(256, seed=3)
    src = tmp_path / "cloud.npz"
    np.savez(src, points=cyl.points, affordance=np.ones(256), instance=np.zeros(256, int))
    assert main(["--input", str(src), "--target", "-1", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["status"] == "no_target"
    bad = tmp_path / "bad.npz"
    np.savez(bad, points=cyl.points)
    assert main(["--input", str(bad), "--target", "0"]) == 2
    assert "missing array 'affordance'" in capsys.readouterr().err
    assert main(["--input", str(src)]) == 2
    assert "pass --target" in capsys.readouterr().err
    assert main(["--demo", "--set", "gripper.max_width=-1"]) == 2
    assert "max_width" in capsys.readouterr().err
