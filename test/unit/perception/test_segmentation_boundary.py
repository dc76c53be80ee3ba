"""boundary.py (the boundary network, its targets, loss and folder) and compass-train-boundary."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest
import torch
from compass_perception.segmentation.boundary import (
    DEFAULT_BOUNDARY_MODEL,
    INPUTS,
    BoundaryModel,
    BoundaryNet,
    boundary_loss,
    edge_targets,
)
from compass_perception.segmentation.geometric import GeometricConfig, GeometricSegmenter
from compass_perception.segmentation.regions import neighbour_pairs
from compass_perception.segmentation.train_boundary import main as train_boundary


def test_edge_targets_mark_one_object_pairs_and_count_only_object_points():
    """Row [0 0 1 -1]: right pairs 0-0 one object, 0-1 two, 1-(-1) two; a pair off the object points does not count."""
    instance = torch.tensor([[[0, 0, 1, -1], [0, 0, 1, -1]]])
    fg = torch.tensor([[[True, True, True, True], [True, True, False, True]]])
    (right, right_mask), (down, down_mask) = edge_targets(instance, fg)
    assert right[0, 0].tolist() == [1.0, 0.0, 0.0] and right_mask[0, 0].tolist() == [True, True, True]
    assert right_mask[0, 1].tolist() == [True, False, False]  # (1, 2) is no object point
    assert down[0, 0].tolist() == [1.0, 1.0, 1.0, 0.0] and down_mask[0, 0].tolist() == [True, True, False, False]


def test_the_loss_falls_when_the_logits_agree_with_the_targets():
    instance = torch.tensor([[[0, 0, 1, 1]] * 3])
    fg = torch.ones_like(instance, dtype=torch.bool)
    (right, _), (down, _) = edge_targets(instance, fg)
    good = torch.zeros(1, 2, 3, 4)
    good[:, 0, :, :-1] = (right * 2 - 1) * 5
    good[:, 1, :-1, :] = (down * 2 - 1) * 5
    assert boundary_loss(good, instance, fg) < 0.05 < boundary_loss(-good, instance, fg)


def test_the_network_takes_any_grid_size_and_round_trips_through_its_folder(tmp_path):
    """Odd sizes are padded inside; saved and loaded, the same probabilities; a wrong folder is refused."""
    torch.manual_seed(0)
    model = BoundaryModel(BoundaryNet(width=4), {"command": "test"})
    x = np.random.default_rng(0).normal(size=(len(INPUTS), 13, 21)).astype(np.float32)
    right, down = model.grid_probability(x)
    assert right.shape == (13, 20) and down.shape == (12, 21)
    with torch.inference_mode():  # the fused channels-last copy gives the plain network's numbers
        plain = torch.sigmoid(model.net(torch.from_numpy(x)[None]))[0].numpy()
    np.testing.assert_allclose(right, plain[0, :, :-1], atol=1e-5)
    np.testing.assert_allclose(down, plain[1, :-1, :], atol=1e-5)
    model.save(tmp_path / "b")
    loaded = BoundaryModel.load(tmp_path / "b")
    np.testing.assert_allclose(loaded.grid_probability(x)[0], right, rtol=1e-5)
    assert loaded.card["command"] == "test"
    # edge_probability picks the same numbers for neighbour_pairs' pairs
    a, b = neighbour_pairs((13, 21))
    edge = loaded.edge_probability(x, a, b)
    np.testing.assert_allclose(edge, np.concatenate([right.ravel(), down.ravel()]), rtol=1e-5)
    config = json.loads((tmp_path / "b" / "config.json").read_text())
    (tmp_path / "b" / "config.json").write_text(json.dumps({**config, "inputs": config["inputs"][:-1]}))
    with pytest.raises(ValueError, match="other inputs"):
        BoundaryModel.load(tmp_path / "b")
    with pytest.raises(FileNotFoundError, match="compass-train-boundary"):
        BoundaryModel.load(tmp_path / "nowhere")


def test_compass_train_boundary_writes_a_model_the_segmenter_runs(tmp_path):
    """Two procedural training frames and one check frame; the segmenter then cuts with the written model."""
    from compass_perception.clutter import render_clutter

    out = tmp_path / "model"
    assert train_boundary(["--out", str(out), "--frames", "2", "--check-frames", "1", "--steps", "2",
                           "--width", "4", "--batch", "2", "--jobs", "1", "--threads", "1"]) == 0
    model = BoundaryModel.load(out)
    card = json.loads((out / "config.json").read_text())
    assert card["train_frames"] == 2 and card["check"]["one_object_pairs"] > 0
    assert "2 rendered clutter frames" in (out / "README.md").read_text()
    assert model.net.out.in_channels == 4
    frame = render_clutter(3, [])
    config = dataclasses.replace(GeometricConfig(), boundary_model=str(out), merge_model="")
    seg = GeometricSegmenter(config)
    seg.keep_inputs = True
    masks = seg.segment(frame.rgb, frame.depth_m, frame.intrinsics)
    assert masks and seg.last_inputs[1].shape[0] == len(INPUTS)
    # cutting every edge (boundary_cut just under 1) leaves no region larger than the noise floor joined
    everything = GeometricSegmenter(dataclasses.replace(config, boundary_cut=0.999999, absorb_pixels=1,
                                                        fragment_radius=0.0, piece_chroma=0.0,
                                                        overhang_height=0.0))
    assert everything.segment(frame.rgb, frame.depth_m, frame.intrinsics) == []


def test_boundary_settings_are_validated_and_help_is_given(capsys):
    with pytest.raises(ValueError, match="boundary_cut"):
        GeometricConfig(boundary_cut=1.0)
    with pytest.raises(SystemExit) as done:
        train_boundary(["--help"])
    assert done.value.code == 0 and "boundary network" in capsys.readouterr().out
    with pytest.raises(SystemExit) as done:
        train_boundary(["--out", "x", "--steps", "0"])
    assert done.value.code == 2


def test_a_merge_model_that_reads_the_boundary_cue_needs_it():
    """The shipped merge model reads the boundary network's output: turning the network off alone is refused."""
    if not (DEFAULT_BOUNDARY_MODEL / "model.safetensors").is_file():
        pytest.skip("no shipped boundary model")
    with pytest.raises(ValueError, match="boundary"):
        GeometricSegmenter(dataclasses.replace(GeometricConfig(), boundary_model=""))
