import json

import numpy as np
import pytest
import torch
from compass_perception.model.modeling_compassnet import CompassNet
from compass_perception.training import infer
from compassnet_helpers import tiny_config


@pytest.fixture
def checkpoint(tiny_text_dir, tmp_path):
    torch.manual_seed(0)
    cfg = tiny_config(tiny_text_dir, ici={"component_radius": 0.05})
    CompassNet(cfg.model).save_pretrained(tmp_path / "ck", cfg)
    return tmp_path / "ck"


def _cloud(path, with_instance=True):
    rng = np.random.default_rng(0)
    pts = np.concatenate([rng.normal(size=(40, 3)) * 0.01 + [0.3 * k, 0, 0] for k in range(2)]).astype(np.float32)
    arrays = {"points": pts}
    if with_instance:
        arrays["instance"] = np.repeat([0, 1], 40)
    np.savez(path, **arrays)
    return path


@pytest.mark.parametrize("with_instance", [True, False])
def test_infer_prints_json_and_writes_affordance(checkpoint, tmp_path, capsys, with_instance):
    """compass-infer prints target/scores/max and writes per-point affordance with --out."""
    cloud = _cloud(tmp_path / "c.npz", with_instance)
    rc = infer.main(["--cloud", str(cloud), "--intent", "cut paper", "--checkpoint", str(checkpoint),
                     "--json", "--out", str(tmp_path / "o.npz"), "--threads", "1"])
    assert rc == 0
    res = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert set(res) >= {"target_instance", "instance_scores", "max_affordance"}
    assert len(res["instance_scores"]) == 2
    out = np.load(tmp_path / "o.npz")
    assert out["affordance"].shape == (80,)


@pytest.mark.parametrize(
    ("arrays", "intent", "match"),
    [
        ({"points": np.zeros((0, 3), np.float32)}, "cut", "empty"),
        ({"points": np.zeros((4, 4), np.float32)}, "cut", "shape"),
        ({"points": np.full((4, 3), np.nan, np.float32)}, "cut", "NaN"),
        ({"xyz": np.zeros((4, 3), np.float32)}, "cut", "no 'points'"),
        ({"points": np.zeros((4, 3), np.float32)}, "", "non-empty"),
    ],
)
def test_infer_bad_input_exit_code_and_message(checkpoint, tmp_path, capsys, arrays, intent, match):
    """Bad clouds or intents exit with code 2 and a message naming the problem."""
    np.savez(tmp_path / "bad.npz", **arrays)
    rc = infer.main(["--cloud", str(tmp_path / "bad.npz"), "--intent", intent, "--checkpoint", str(checkpoint)])
    assert rc == 2
    assert match in capsys.readouterr().err


def test_eval_accumulates_with_the_metrics_module(checkpoint):
    """evaluate() over synthetic batches reports positives' metrics, negatives' abstention, per-affordance."""
    from compass_perception.training.evaluate import calibrate_abstention, evaluate
    from compassnet_helpers import SyntheticScenes, collate_scenes
    from torch.utils.data import DataLoader

    model = CompassNet.from_pretrained(checkpoint)
    loader = DataLoader(SyntheticScenes(8, seed=3), batch_size=4, collate_fn=collate_scenes)
    res = evaluate(model, loader, progress=False)
    assert res["n_positive"] == 6 and res["n_negative"] == 2
    assert 0 <= res["aiou"] <= 1 and 0 <= res["abstention_accuracy"] <= 1
    assert set(res["per_affordance"]) == {"cut"}
    assert all(row["n_positive"] > 0 for row in res["per_category"].values()) and res["per_category"]
    cal = calibrate_abstention(model, loader, progress=False)
    assert 0 < cal["abstain_threshold"] < 1


def test_threshold_rule_takes_the_middle_of_tied_thresholds():
    """A cleanly separated split ties over a range of thresholds: the middle one is chosen, not the lowest."""
    from compass_perception.training.evaluate import choose_threshold

    neg_scores, pos_scores = np.array([0.05, 0.09]), np.array([0.51, 0.7, 0.9])
    m = np.concatenate([neg_scores, pos_scores])
    negative = np.array([True, True, False, False, False])
    res = choose_threshold(m, negative, np.array([False, False, True, True, True]))
    assert res["balanced_accuracy"] == 1.0
    assert res["tied_thresholds"][0] == 0.1 and res["tied_thresholds"][-1] == 0.5
    assert res["abstain_threshold"] == 0.3
    # a wrong choice among positives still counts against them at every threshold
    res = choose_threshold(m, negative, np.array([False, False, False, True, True]))
    assert res["balanced_accuracy"] == pytest.approx((2 / 3 + 1) / 2)


def test_threshold_rule_with_an_abstention_floor():
    """--min-abstention: the best target accuracy among thresholds abstaining on enough negatives."""
    from compass_perception.training.evaluate import choose_threshold

    # 10 negatives spread up to 0.35, 4 right positives from 0.15: a 0.9 floor must abstain on 9 of 10
    # negatives, so it goes above 0.19 (losing the positive at 0.15) and stays at or below 0.25 (keeping the rest)
    neg = np.array([0.01, 0.03, 0.05, 0.07, 0.09, 0.11, 0.13, 0.17, 0.19, 0.35])
    pos = np.array([0.15, 0.25, 0.6, 0.8])
    m, negative = np.concatenate([neg, pos]), np.array([True] * 10 + [False] * 4)
    right = ~negative
    balanced = choose_threshold(m, negative, right)
    floored = choose_threshold(m, negative, right, min_abstention=0.9)
    assert balanced["rule"] == "balanced" and floored["rule"].endswith(">= 0.9")
    thr = floored["abstain_threshold"]
    assert (m[negative] < thr).mean() >= 0.9 and 0.19 < thr <= 0.25
    assert floored["tied_thresholds"] == [0.2, 0.22, 0.24]
    # a floor no threshold of the grid reaches (a negative above 0.98) falls back to the balanced rule
    m[9] = 0.99
    assert choose_threshold(m, negative, right, min_abstention=0.95)["rule"] == "balanced"


def test_calibrate_a_trained_run_on_val_with_and_without_an_abstention_floor(tiny_text_dir, tiny_bench, tmp_path):
    """compass-train then compass-eval --calibrate: all of val, the threshold written into the checkpoint.

    With --min-abstention the chosen point abstains enough, and no other that does answers more.
    """
    from compass_perception.benchmark.dataset import CompassDataset
    from compass_perception.model.configuration_compassnet import save_config
    from compass_perception.training import evaluate
    from compass_perception.training import train as train_cli

    data = tiny_bench
    cfg = tiny_config(tiny_text_dir, train={"intent_warm_start_steps": 0})
    save_config(cfg, tmp_path / "cfg.yaml")
    rc = train_cli.main(["--config", str(tmp_path / "cfg.yaml"), "--data", str(data), "--out", str(tmp_path / "run"),
                         "--max-steps", "1", "--no-progress"])
    assert rc == 0
    ck = tmp_path / "run" / "final"
    common = ["--checkpoint", str(ck), "--data", str(data), "--split", "val", "--calibrate", "--points", "32",
              "--no-progress", "--json"]
    assert evaluate.main(common + ["--out", str(tmp_path / "cal.json")]) == 0
    res = json.loads((tmp_path / "cal.json").read_text())
    assert res["n_samples"] == len(CompassDataset(data, "val"))
    assert CompassNet.from_pretrained(ck).cfg.head.abstain_threshold == res["abstain_threshold"]
    assert res["rule"] == "balanced"
    assert evaluate.main(common + ["--min-abstention", "0.9", "--out", str(tmp_path / "floor.json")]) == 0
    floor = json.loads((tmp_path / "floor.json").read_text())
    table = {thr: (pa, na) for thr, pa, na in floor["sweep"]}
    reachable = any(na >= 0.9 for _, na in table.values())
    assert (floor["rule"] != "balanced") == reachable
    if reachable:  # the floor held: the chosen point abstains enough, and none that does answers more
        assert table[floor["abstain_threshold"]][1] >= 0.9
        best = max(pa for pa, na in table.values() if na >= 0.9)
        assert table[floor["abstain_threshold"]][0] == best
    assert CompassNet.from_pretrained(ck).cfg.head.abstain_threshold == floor["abstain_threshold"]


def test_sweep_reports_every_threshold_and_changes_nothing(checkpoint, tiny_bench, tmp_path, capsys):
    """compass-eval --sweep works on a test split, lists the calibration grid and leaves the config alone."""
    from compass_perception.training import evaluate

    before = (checkpoint / "config.yaml").read_text()
    args = ["--checkpoint", str(checkpoint), "--data", str(tiny_bench), "--split", "test_unseen", "--points", "32",
            "--max-samples", "12", "--no-progress", "--sweep"]
    assert evaluate.main(args + ["--out", str(tmp_path / "sweep.json")]) == 0
    res = json.loads((tmp_path / "sweep.json").read_text())
    assert [r["threshold"] for r in res["sweep"]] == pytest.approx(np.linspace(0.02, 0.98, 49))
    assert res["n_samples"] == 12
    assert res["checkpoint_threshold"] == CompassNet.from_pretrained(checkpoint).cfg.head.abstain_threshold
    assert all(0 <= r["target_accuracy"] <= 1 and 0 <= r["abstention_accuracy"] <= 1 for r in res["sweep"])
    # abstaining more never answers more positives
    acc = [r["target_accuracy"] for r in res["sweep"]]
    assert all(a >= b for a, b in zip(acc[:-1], acc[1:], strict=True))
    assert "threshold  target abstain" in capsys.readouterr().out
    assert (checkpoint / "config.yaml").read_text() == before
    assert evaluate.main(args + ["--calibrate"]) == 2
    assert "exclusive" in capsys.readouterr().err
    assert evaluate.main(args + ["--min-abstention", "0.9"]) == 2  # only a calibration takes a floor
    assert "--min-abstention needs --calibrate" in capsys.readouterr().err


def test_infer_text_path_finds_a_moved_text_encoder(tiny_text_dir, tmp_path, capsys):
    """--text-path: the checkpoint's recorded text encoder dir is gone, the given one is used."""
    import shutil

    recorded = shutil.copytree(tiny_text_dir, tmp_path / "gone")
    torch.manual_seed(0)
    cfg = tiny_config(recorded, ici={"component_radius": 0.05})
    CompassNet(cfg.model).save_pretrained(tmp_path / "ck", cfg)
    shutil.rmtree(recorded)
    cloud = _cloud(tmp_path / "c.npz")
    base = ["--cloud", str(cloud), "--intent", "cut paper", "--checkpoint", str(tmp_path / "ck"), "--json"]
    assert infer.main(base) == 2
    assert "--text-path" in capsys.readouterr().err
    assert infer.main([*base, "--text-path", str(tiny_text_dir)]) == 0
    assert "target_instance" in json.loads(capsys.readouterr().out.strip().splitlines()[-1])
