import numpy as np
import pytest
import torch
from compass_perception.model.modeling_compassnet import CompassNet
from compass_perception.model.predictor import CompassPredictor, default_checkpoint
from compassnet_helpers import tiny_config


@pytest.fixture
def checkpoint(tiny_bert_dir, tmp_path):
    torch.manual_seed(0)
    cfg = tiny_config(tiny_bert_dir, ici={"component_radius": 0.05})
    CompassNet(cfg.model).save_pretrained(tmp_path / "ck", cfg)
    return tmp_path / "ck"


def _scene(seed=0):
    rng = np.random.default_rng(seed)
    pts = np.concatenate([rng.normal(size=(50, 3)) * 0.01 + [0.3 * k, 0, 0] for k in range(3)]).astype(np.float32)
    return pts, np.repeat(np.array([4, 7, 9]), 50)


def test_predict_returns_the_documented_fields(checkpoint):
    """Predict gives per-point affordance, per-instance ids/scores, a target from the ids or -1."""
    pred = CompassPredictor.from_checkpoint(checkpoint).predict(*_scene(), "I want to cut paper")
    assert pred.affordance.shape == (150,) and pred.affordance.dtype == np.float32
    assert pred.instance_ids.tolist() == [4, 7, 9]
    assert pred.instance_scores.shape == (3,)
    assert pred.target_instance in (-1, 4, 7, 9)
    assert pred.max_affordance == pytest.approx(float(pred.affordance.max()))


def test_missing_instances_come_from_radius_components(checkpoint):
    """Without labels, three separated blobs become three instances (ICI step 1)."""
    predictor = CompassPredictor.from_checkpoint(checkpoint)
    pts, _ = _scene()
    pred = predictor.predict(pts, None, "I want to cut paper")
    assert pred.instance_ids.tolist() == [0, 1, 2]


@pytest.mark.parametrize(
    ("points", "instance", "intent", "match"),
    [
        (np.zeros((0, 3), np.float32), None, "cut", "empty"),
        (np.zeros((5, 2), np.float32), None, "cut", r"shape \(N, 3\)"),
        (np.full((5, 3), np.nan, np.float32), None, "cut", "NaN"),
        (np.zeros((5, 3), np.float32), np.zeros(4, np.int64), "cut", "match points"),
        (np.zeros((5, 3), np.float32), -np.ones(5, np.int64), "cut", ">= 0"),
        (np.zeros((5, 3), np.float32), None, "  ", "non-empty"),
    ],
)
def test_bad_inputs_raise_clear_errors(checkpoint, points, instance, intent, match):
    """Empty/NaN/misshapen clouds, bad labels and empty intents are ValueErrors naming the problem."""
    with pytest.raises(ValueError, match=match):
        CompassPredictor.from_checkpoint(checkpoint).predict(points, instance, intent)


def test_missing_checkpoint_is_a_clear_error(tmp_path):
    """A checkpoint path that does not exist names itself."""
    with pytest.raises(ValueError, match="not found"):
        CompassPredictor.from_checkpoint(tmp_path / "nope")


@pytest.mark.skipif(not (default_checkpoint() / "model.safetensors").is_file(), reason="no shipped checkpoint yet")
def test_shipped_checkpoint_loads_and_predicts():
    """The checkpoint inside the package loads with path=None and predicts on a 3-object scene."""
    pred = CompassPredictor.from_checkpoint().predict(*_scene(), "I want to cut paper")
    assert pred.affordance.shape == (150,)


def test_shipped_checkpoint_by_name():
    """A checkpoint shipped in the package can be named instead of given as a path (node parameter values)."""
    named = CompassPredictor.from_checkpoint(default_checkpoint().name)
    assert named.predict(*_scene(), "I want to cut paper").affordance.shape == (150,)


def test_text_encoder_path_given_at_load_time(tiny_bert_dir, tmp_path):
    """A text.kind=hf checkpoint whose recorded text encoder dir is gone loads with text_path.

    Without it the error names the missing directory and how to give it.
    """
    import shutil

    here = shutil.copytree(tiny_bert_dir, tmp_path / "elsewhere" / "tiny_bert")
    recorded = shutil.copytree(tiny_bert_dir, tmp_path / "training_machine" / "tiny_bert")
    torch.manual_seed(0)
    cfg = tiny_config(recorded, ici={"component_radius": 0.05})
    CompassNet(cfg.model).save_pretrained(tmp_path / "ck", cfg)
    reference = CompassPredictor.from_checkpoint(tmp_path / "ck").predict(*_scene(), "I want to cut paper")
    shutil.rmtree(recorded)
    with pytest.raises(ValueError, match=r"not found at .*training_machine.*--text-path"):
        CompassPredictor.from_checkpoint(tmp_path / "ck")
    moved = CompassPredictor.from_checkpoint(tmp_path / "ck", text_path=here).predict(*_scene(), "I want to cut paper")
    np.testing.assert_allclose(moved.affordance, reference.affordance, atol=1e-6)
    assert moved.target_instance == reference.target_instance


def test_text_path_does_not_apply_to_the_packaged_minilm():
    with pytest.raises(ValueError, match="does not apply"):
        CompassPredictor.from_checkpoint(text_path="/somewhere")
