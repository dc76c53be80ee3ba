from pathlib import Path

import pytest
from compass_perception.model.configuration_compassnet import (
    ExperimentConfig,
    config_from_dict,
    load_config,
    save_config,
)

REPO = Path(__file__).resolve().parents[3]


def test_repo_configs_load_and_ablations_differ_from_base():
    """config/compassnet.yaml and every config/ablations/*.yaml validate; each ablation changes the model."""
    base = load_config(REPO / "config" / "compassnet.yaml")
    assert base.model.fusion == "ici" and base.model.bcr.enabled
    ablations = sorted((REPO / "config" / "ablations").glob("*.yaml"))
    assert {p.stem for p in ablations} >= {
        "global_baseline", "no_ici", "no_background", "no_group_loss", "no_gated_propagation",
        "no_bcr", "no_tg_softmax", "no_tp_hardneg",
    }
    for p in ablations:
        cfg = load_config(p)
        assert cfg.model != base.model, p.name
        assert cfg.train == base.train, p.name


def test_the_default_recipe_fits_a_frozen_intent_classifier_and_its_baseline_shares_it():
    """config/compassnet_default.yaml weighs the written bank and freezes the classifier; the baseline inherits that."""
    default = load_config(REPO / "config" / "compassnet_default.yaml")
    baseline = load_config(REPO / "config" / "compassnet_default_baseline.yaml")
    for cfg in (default, baseline):
        assert cfg.train.intent_bank_weight == 0.5 and cfg.train.freeze_intent_classifier
        assert cfg.train.intents == default.train.intents and cfg.model.head == default.model.head
    assert baseline.model.fusion == "global" and default.model.fusion == "ici"


def test_overrides_and_round_trip(tmp_path):
    """Dotted overrides parse as YAML; the saved resolved config loads back equal."""
    cfg = load_config(REPO / "config" / "compassnet.yaml", ["model.bcr.enabled=false", "train.max_steps=7"])
    assert cfg.model.bcr.enabled is False and cfg.train.max_steps == 7
    save_config(cfg, tmp_path / "c.yaml")
    assert load_config(tmp_path / "c.yaml") == cfg
    assert config_from_dict(cfg.to_dict()) == cfg


@pytest.mark.parametrize(
    ("data", "match"),
    [
        ({"model": {"fusion": "late"}}, "fusion must be"),
        ({"model": {"ici": {"idw_power": 3}}}, "idw_power"),
        ({"model": {"ici": {"nope": 1}}}, r"unknown config key\(s\) model.ici.nope"),
        ({"model": {"bcr": {"gamma": 1.0}}}, "gamma must be > 1"),
        ({"model": {"encoder": {"dim": 30}, "ici": {"num_heads": 4}}}, "divisible"),
        ({"train": {"batch_size": 0}}, "batch_size"),
        ({"model": {"text": {"kind": "hf"}}}, "needs text.path"),
    ],
)
def test_invalid_configs_name_the_problem(data, match):
    """Bad values raise ValueError saying which field to fix."""
    with pytest.raises(ValueError, match=match):
        config_from_dict(data)


def test_missing_file_and_bad_override(tmp_path):
    """A missing file or a malformed override is a clear error."""
    with pytest.raises(ValueError, match="not found"):
        load_config(tmp_path / "missing.yaml")
    with pytest.raises(ValueError, match="section.key=value"):
        load_config(None, ["model.fusion"])
    assert isinstance(load_config(None), ExperimentConfig)


def test_configs_written_before_intent_matching_still_load():
    """A checkpoint config without the intent-matching fields rebuilds the paper's model (matching off)."""
    old = config_from_dict({"model": {"head": {"hidden": 64, "instance_score": "max", "abstain_threshold": 0.84}},
                            "train": {}})
    assert old.model.head.intent_match is False and old.model.loss.lambda_cat == 0.0
    current = load_config(REPO / "config" / "compassnet.yaml")
    assert current.model.head.intent_match is True and current.model.loss.lambda_cat > 0
    for name in ("paper", "global_baseline", "no_bcr"):
        assert load_config(REPO / "config" / "ablations" / f"{name}.yaml").model.head.intent_match is False
