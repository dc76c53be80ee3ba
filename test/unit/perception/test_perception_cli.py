"""compass-perceive on files: JSON contract, overlay and clouds written, settings files, clear errors."""

from __future__ import annotations

import json
import subprocess
import sys

import cv2
import numpy as np
import pytest
from compass_perception.perceive_cli import main
from unit.perception.perception_synthetic import render_table_scene


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    root = tmp_path_factory.mktemp("frame")
    frame = render_table_scene(320, 240)
    cv2.imwrite(str(root / "color.png"), cv2.cvtColor(frame.rgb, cv2.COLOR_RGB2BGR))
    cv2.imwrite(str(root / "depth.png"), np.nan_to_num(frame.depth * 1000, nan=0).round().astype(np.uint16))
    np.save(root / "depth.npy", frame.depth)
    k = frame.intrinsics
    return root, [str(k.fx), str(k.fy), str(k.cx), str(k.cy)], frame


def _args(root, intr, depth="depth.png", *extra):
    return ["--color", str(root / "color.png"), "--depth", str(root / depth), "--intrinsics", *intr,
            "--out", str(root / "out"), *extra]


def test_json_output_and_files(files, capsys):
    """--json prints the documented object fields; overlay.png and objects.npz are written."""
    root, intr, frame = files
    assert main(_args(root, intr, "depth.png", "--depth-scale", "0.001", "--json")) == 0
    out = json.loads(capsys.readouterr().out)
    assert len(out["objects"]) == frame.n_objects
    for obj in out["objects"]:
        assert set(obj) == {"instance_id", "label", "score", "bbox", "n_points", "n_mask_pixels", "centroid",
                            "extent"}
        assert obj["n_mask_pixels"] >= obj["n_points"] and all(0.01 < e < 0.5 for e in obj["extent"])
        assert len(obj["bbox"]) == 4 and len(obj["centroid"]) == 3 and obj["n_points"] > 0
        assert 0.3 < obj["centroid"][2] < 1.2
    overlay = cv2.imread(out["overlay"])
    assert overlay.shape == (240, 320, 3)
    assert not np.array_equal(cv2.cvtColor(overlay, cv2.COLOR_BGR2RGB), frame.rgb)
    clouds = np.load(out["clouds"])
    assert clouds["object_0_points"].shape[1] == 3 and clouds["scene_points"].shape[0] > 0


def test_npy_depth_gives_the_same_objects(files, capsys):
    """Float metres in .npy and millimetre PNG agree to the PNG's 1 mm quantisation."""
    root, intr, _ = files
    main(_args(root, intr, "depth.png", "--json"))
    png = json.loads(capsys.readouterr().out)["objects"]
    main(_args(root, intr, "depth.npy", "--json"))
    npy = json.loads(capsys.readouterr().out)["objects"]
    assert [o["bbox"] for o in png] == [o["bbox"] for o in npy]
    assert np.allclose([o["centroid"] for o in png], [o["centroid"] for o in npy], atol=4e-3)


def test_params_file_and_overrides(files, capsys, tmp_path):
    """Settings come from a node parameter file and --set; unknown names are refused."""
    root, intr, _ = files
    params = tmp_path / "p.yaml"
    params.write_text("perception_node:\n  ros__parameters:\n    points_per_object: 100\n    slop: 0.1\n")
    assert main(_args(root, intr, "depth.png", "--params-file", str(params), "--json")) == 0
    assert all(o["n_points"] == 100 for o in json.loads(capsys.readouterr().out)["objects"])
    assert main(_args(root, intr, "depth.png", "--set", "geometric.nope=1")) == 2
    assert "unknown perception parameter 'geometric.nope'" in capsys.readouterr().err


@pytest.mark.parametrize("mutate, message", [
    (lambda a: a[:1] + ["/nonexistent.png"] + a[2:], "cannot read colour image"),
    (lambda a: a + ["--intrinsics", "0", "1", "2", "3"], "fx, fy > 0"),
    (lambda a: a + ["--depth-scale", "-1"], "depth scale"),
])
def test_bad_inputs_exit_2_with_a_message(files, capsys, mutate, message):
    """Missing files and bad numbers: exit status 2 and a one-line reason on stderr."""
    root, intr, _ = files
    assert main(mutate(_args(root, intr))) == 2
    assert message in capsys.readouterr().err


def test_help_runs_as_a_command():
    """`compass-perceive --help` works from the installed entry point's module."""
    out = subprocess.run([sys.executable, "-m", "compass_perception.perceive_cli", "--help"],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 0 and "--intrinsics" in out.stdout and "--json" in out.stdout


@pytest.mark.parametrize("extra, message", [
    (["--depth-scale", "1000"], "the scale looks inverted"),  # units per metre, Open3D's convention
    (["--depth-scale", "1000"], "try --depth-scale 0.001"),
    (["--depth-scale", "1"], "likely millimetres read as metres"),
    (["--depth-scale", "1"], "--depth-scale 1 (metres per unit)"),
    (["--intrinsics", "nan", "1", "2", "3"], "--intrinsics FX FY CX CY"),
])
def test_implausible_depth_scale_and_intrinsics_are_explained(files, capsys, extra, message):
    """A scale that puts the median depth outside 0.1-10 m, or unusable intrinsics: exit 2 naming the fix."""
    root, intr, _ = files
    assert main(_args(root, intr, "depth.png", *extra)) == 2
    assert message in capsys.readouterr().err


def test_depth_of_another_size_or_without_valid_pixels_is_refused(files, capsys):
    """Depth not registered to colour, or all zero: exit 2 with the sizes / the scale assumed."""
    root, intr, frame = files
    cv2.imwrite(str(root / "small.png"), np.full((200, 320), 700, np.uint16))
    cv2.imwrite(str(root / "zero.png"), np.zeros((240, 320), np.uint16))
    assert main(_args(root, intr, "small.png")) == 2
    assert "depth is 320x200 but colour is 320x240" in capsys.readouterr().err
    assert main(_args(root, intr, "zero.png")) == 2
    assert "no valid pixel" in (err := capsys.readouterr().err) and "--depth-scale 0.001" in err


def test_an_empty_result_comes_with_a_warning(files, capsys):
    """No object segmented (a workspace that ends before the table): exit 0, and a warning saying why."""
    root, intr, _ = files
    assert main(_args(root, intr, "depth.png", "--set", "workspace.z_max=0.3", "--json")) == 0
    captured = capsys.readouterr()
    assert json.loads(captured.out)["objects"] == []
    assert "warning: no object was segmented" in captured.err and "(workspace z 0.1-0.3 m)" in captured.err
