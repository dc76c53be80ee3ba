"""Written training intents (train.intents) and fine-tuning from a checkpoint (train.init_from)."""

import json

import numpy as np
import pytest
import torch
from compass_perception.benchmark.vocabulary import CATEGORY_INDEX
from compass_perception.model.modeling_compassnet import CompassNet
from compass_perception.training.intent_bank import EVALUATION_INTENTS, IntentBank, load_intents
from compass_perception.training.multiquery import CompositionQueries
from compass_perception.training.train import bank_weights, train
from compassnet_helpers import SyntheticScenes, collate_scenes, tiny_config

BANK = EVALUATION_INTENTS.with_name("training_intents.json")


def _bank(tmp_path, entries):
    f = tmp_path / "bank.json"
    f.write_text(json.dumps({"intents": entries}))
    return f


def test_swaps_keep_the_meaning_of_the_query(tmp_path):
    f = _bank(tmp_path, [
        {"text": "slice the cheese for me", "category": "knife", "affordance": "cut", "style": "purpose"},
        {"text": "pass me the scissors", "category": "scissors", "affordance": "cut", "style": "explicit"},
        {"text": "walk my iguana", "category": None, "affordance": None, "style": "negative"},
    ])
    bank = IntentBank(f, rate=1.0, evaluation=None)
    rng = np.random.default_rng(0)
    pos = {"kind": "positive", "target_category": "knife", "affordance": "cut", "text": "generated"}
    absent = {"kind": "negative", "purpose_category": "scissors", "affordance": "cut", "text": "generated"}
    none = {"kind": "negative", "purpose_category": None, "affordance": "cut", "text": "generated"}
    other = {"kind": "positive", "target_category": "mug", "affordance": "contain", "text": "generated"}
    assert bank.text(pos, rng) == "slice the cheese for me"
    assert bank.text(absent, rng) == "pass me the scissors"
    assert bank.text(none, rng) == "walk my iguana"
    assert bank.text(other, rng) == "generated"  # nothing in the bank means this: the text stays
    assert IntentBank(f, rate=0.0, evaluation=None).text(pos, rng) == "generated"
    texts, labels = bank.intents()
    assert labels == [CATEGORY_INDEX["knife"], CATEGORY_INDEX["scissors"], len(CATEGORY_INDEX)]
    assert len(texts) == len(bank) == 3


def test_a_bank_repeating_an_evaluation_intent_is_refused(tmp_path):
    held = load_intents(EVALUATION_INTENTS)[0]
    f = _bank(tmp_path, [{**held, "text": held["text"].upper() + "!"}])
    with pytest.raises(ValueError, match="evaluation intents are never trained on"):
        IntentBank(f)
    with pytest.raises(ValueError, match="vocabulary does not have"):
        IntentBank(_bank(tmp_path, [{"text": "x", "category": "mug", "affordance": "ride", "style": "purpose"}]))


def test_the_shipped_bank_is_disjoint_from_the_evaluation_intents():
    bank = IntentBank(BANK)  # raises on any overlap
    assert len(bank) >= 500
    assert len(bank.negatives) >= 100


def test_composition_queries_use_the_bank_and_its_warm_start_texts(tiny_bench, tmp_path):
    f = _bank(tmp_path, [{"text": "nothing here fits, walk my iguana", "category": None, "affordance": None,
                          "style": "negative"}])
    plain = CompositionQueries(tiny_bench, "train", 64, 4, seed=0)
    swapped = CompositionQueries(tiny_bench, "train", 64, 4, seed=0, bank=IntentBank(f, rate=1.0))
    texts = [t for i in range(len(plain)) for t in swapped[i]["text"]]
    negatives = sum(n for i in range(len(plain)) for n in plain[i]["negative"])
    assert 0 < texts.count("nothing here fits, walk my iguana") <= negatives
    assert len(swapped.intents()[0]) == len(plain.intents()[0]) + 1
    n = len(swapped.intents()[0])
    w = bank_weights(swapped, n, 0.25)  # the bank's one text carries a quarter of the warm start's loss
    assert w[-1] == pytest.approx(0.25) and sum(w[:-1]) == pytest.approx(0.75) and len(set(w[:-1])) == 1
    with pytest.raises(ValueError, match="written intent bank"):
        bank_weights(plain, len(plain.intents()[0]), 0.25)


def test_the_bank_weight_is_validated():
    from compass_perception.model.configuration_compassnet import TrainConfig

    assert TrainConfig(intents="bank.json", intent_bank_weight=0.5).intent_bank_weight == 0.5
    with pytest.raises(ValueError, match="needs train.intents"):
        TrainConfig(intent_bank_weight=0.5)
    with pytest.raises(ValueError, match=r"in \[0, 1\]"):
        TrainConfig(intents="bank.json", intent_bank_weight=1.5)


def test_init_from_starts_from_the_checkpoint_weights(tiny_text_dir, tmp_path):
    data = SyntheticScenes(8, seed=0)
    first = train(tiny_config(tiny_text_dir, train={"epochs": 1, "max_steps": 2}), data, None, tmp_path / "a",
                  collate_scenes, progress=False)
    cfg = tiny_config(tiny_text_dir, train={"epochs": 1, "max_steps": 1, "init_from": str(first),
                                            "lr_ici": 1e-12, "lr_bcr": 1e-12, "warmup_steps": 1})
    second = train(cfg, data, None, tmp_path / "b", collate_scenes, progress=False)
    a = CompassNet.from_pretrained(first).state_dict()
    b = CompassNet.from_pretrained(second).state_dict()
    same = [torch.allclose(a[k].float(), b[k].float(), atol=1e-6) for k in a if not k.startswith("text_encoder")]
    assert all(same)


def test_the_calibration_intents_are_neither_trained_on_nor_evaluation_intents():
    from compass_perception.training.intent_bank import _normal

    cal = {_normal(e["text"]) for e in load_intents(BANK.with_name("calibration_intents.json"))}
    train_texts = {_normal(e["text"]) for e in load_intents(BANK)}
    held = {_normal(e["text"]) for e in load_intents(EVALUATION_INTENTS)}
    assert len(cal) >= 200 and not cal & train_texts and not cal & held
