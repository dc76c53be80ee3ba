"""compass-fit-shape-prior on a generated benchmark: the written checkpoint carries the fitted prior."""

import json

import torch
from compass_perception.model.modeling_compassnet import CompassNet
from compass_perception.training import fit_shape_prior
from compassnet_helpers import tiny_config

CATEGORY_MATCH = {"head": {"intent_match": True, "match_categories": True}, "loss": {"lambda_cat": 0.5}}


def _checkpoint(tiny_text_dir, path, **sections):
    torch.manual_seed(0)
    cfg = tiny_config(tiny_text_dir, **sections)
    CompassNet(cfg.model).save_pretrained(path, cfg)
    (path / "README.md").write_text("card")
    return path


def test_fit_writes_a_checkpoint_with_the_prior(tiny_text_dir, tiny_bench, tmp_path, capsys):
    src = _checkpoint(tiny_text_dir, tmp_path / "ck", **CATEGORY_MATCH)
    out = tmp_path / "with_prior"
    rc = fit_shape_prior.main(["--checkpoint", str(src), "--data", str(tiny_bench), "--steps", "30",
                               "--weight", "0.5", "--out", str(out), "--no-progress"])
    assert rc == 0, capsys.readouterr().err
    report = json.loads((out / "shape_prior_fit.json").read_text())
    assert report["instances"] > 0 and report["data"][0]["split"] == "train" and report["weight"] == 0.5
    assert len(report["commit"]) >= 7 and report["command"].startswith("compass-fit-shape-prior")
    assert (out / "README.md").read_text() == "card"
    model = CompassNet.from_pretrained(out)
    assert model.cfg.head.shape_prior == 0.5
    before = CompassNet.from_pretrained(src).state_dict()
    after = model.state_dict()
    assert all(torch.equal(before[k], after[k]) for k in before)  # the rest of the model is untouched
    std = after["match.shape_prior.feature_std"]
    assert not torch.equal(std, torch.ones_like(std))  # fitted, not the initial buffers


def test_fit_refuses_test_splits_and_models_without_category_matching(tiny_text_dir, tiny_bench, tmp_path, capsys):
    src = _checkpoint(tiny_text_dir, tmp_path / "ck", **CATEGORY_MATCH)
    rc = fit_shape_prior.main(["--checkpoint", str(src), "--data", str(tiny_bench), "--split", "test_unseen",
                               "--out", str(tmp_path / "o")])
    assert rc == 2 and "never on a test split" in capsys.readouterr().err
    plain = _checkpoint(tiny_text_dir, tmp_path / "plain")
    rc = fit_shape_prior.main(["--checkpoint", str(plain), "--data", str(tiny_bench), "--out", str(tmp_path / "o")])
    assert rc == 2 and "category-factorised matching" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()
