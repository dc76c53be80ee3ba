import pytest
import torch
from compass_perception.benchmark.vocabulary import CATEGORIES
from compass_perception.model.modeling_compassnet import CompassNet, dice_loss, focal_loss, normalise_scene
from compassnet_helpers import SyntheticScenes, collate_scenes, tiny_config, tiny_model_config

MATCH = {"head": {"intent_match": True}, "loss": {"lambda_cat": 0.5}}
CATEGORY_MATCH = {"head": {"intent_match": True, "match_categories": True}, "loss": {"lambda_cat": 0.5}}
ABLATIONS = {
    "full": {},
    "no_ici": {"fusion": "global"},
    "no_background": {"ici": {"background_token": False}},
    "no_group_loss": {"ici": {"group_loss": False}},
    "no_gated_propagation": {"ici": {"propagation": "nearest", "gate": "add"}},
    "no_bcr": {"bcr": {"enabled": False}},
    "no_tg": {"bcr": {"tg_softmax": False}},
    "no_tp": {"bcr": {"tp_hardneg": False}},
    "global_baseline": {"fusion": "global", "bcr": {"enabled": False}, "encoder": {"instance_bounded": False}},
    "intent_match": MATCH,
    "global_intent_match": {"fusion": "global", "head": {"intent_match": True}},
    "category_match": CATEGORY_MATCH,
}


def _batch(n: int = 4, seed: int = 0, points: int = 64) -> dict:
    ds = SyntheticScenes(n, seed=seed, points=points)
    return collate_scenes([ds[i] for i in range(n)])


@pytest.mark.parametrize("name", sorted(ABLATIONS))
def test_every_ablation_builds_trains_and_predicts(name, tiny_bert_dir):
    """Each ablation row builds, gives a finite loss with gradients, and predicts valid outputs."""
    torch.manual_seed(0)
    model = CompassNet(tiny_model_config(tiny_bert_dir, **ABLATIONS[name]))
    batch = _batch()
    loss, logs = model(batch)
    assert torch.isfinite(loss) and logs["loss"] == pytest.approx(float(loss.detach()))
    loss.backward()
    grads = [p.grad for p in model.parameters() if p.requires_grad]
    assert any(g is not None and g.abs().sum() > 0 for g in grads)
    model.eval()
    with torch.no_grad():  # the validation path: losses in eval mode
        assert torch.isfinite(model(batch)[0])
    out = model.predict(batch)
    assert out.affordance.shape == (4, 192)
    assert float(out.affordance.min()) >= 0 and float(out.affordance.max()) <= 1
    assert out.instance_ids.tolist() == [[0, 1, 2]] * 4
    assert out.target_instance.shape == (4,)


def test_loss_terms_follow_the_config(tiny_bert_dir):
    """Switched-off modules contribute no loss term; switched-on ones do."""
    batch = _batch()
    full = CompassNet(tiny_model_config(tiny_bert_dir))
    assert {"focal", "dice", "grp", "tg", "tp"} <= set(full(batch)[1])
    none = CompassNet(tiny_model_config(tiny_bert_dir, ici={"group_loss": False}, bcr={"enabled": False}))
    assert set(none(batch)[1]) == {"focal", "dice", "loss"}


def test_padding_does_not_change_predictions(tiny_bert_dir):
    """A scene predicts the same alone and padded inside a batch with a bigger scene."""
    torch.manual_seed(0)
    model = CompassNet(tiny_model_config(tiny_bert_dir)).eval()
    ds_small, ds_big = SyntheticScenes(1, seed=1, n_obj=2), SyntheticScenes(1, seed=2, n_obj=3)
    alone = model.predict(collate_scenes([ds_small[0]]))
    mixed = model.predict(collate_scenes([ds_small[0], ds_big[0]]))
    assert torch.allclose(alone.affordance[0], mixed.affordance[0, :128], atol=1e-5)
    assert (mixed.affordance[0, 128:] == 0).all()
    assert mixed.instance_ids[0].tolist() == [0, 1, -1]


def test_coordinates_are_normalised_inside_the_model(tiny_bert_dir):
    """Translating and scaling the metric cloud (camera frame) leaves the prediction unchanged."""
    torch.manual_seed(0)
    model = CompassNet(tiny_model_config(tiny_bert_dir)).eval()
    batch = _batch(2)
    moved = dict(batch, points=batch["points"] * 3.0 + torch.tensor([0.5, -2.0, 1.5]))
    a, b = model.predict(batch), model.predict(moved)
    assert torch.allclose(a.affordance, b.affordance, atol=1e-4)
    xyz = normalise_scene(moved["points"], moved["instance"] >= 0)
    assert float(xyz.norm(dim=-1).max()) == pytest.approx(1.0, abs=1e-5)


def test_abstains_below_threshold_and_picks_highest_instance(tiny_bert_dir):
    """target_instance is the top-scoring instance, or -1 when max affordance < threshold."""
    batch = _batch(2)
    for thr, expect_abstain in ((1.0, True), (0.0, False)):
        model = CompassNet(tiny_model_config(tiny_bert_dir, head={"abstain_threshold": thr})).eval()
        out = model.predict(batch)
        if expect_abstain:
            assert (out.target_instance == -1).all()
        else:
            best = out.instance_ids.gather(1, out.instance_scores.argmax(1, keepdim=True)).squeeze(1)
            assert torch.equal(out.target_instance, best)


def test_bcr_adds_no_inference_cost(tiny_bert_dir):
    """BCR is training-only: same predictions with its modules removed, and no inference parameters."""
    torch.manual_seed(0)
    with_bcr = CompassNet(tiny_model_config(tiny_bert_dir)).eval()
    without = CompassNet(tiny_model_config(tiny_bert_dir, bcr={"enabled": False})).eval()
    missing, unexpected = without.load_state_dict(with_bcr.state_dict(), strict=False)
    assert not missing and all(k.startswith("bcr.") for k in unexpected)
    batch = _batch(2)
    assert torch.equal(with_bcr.predict(batch).affordance, without.predict(batch).affordance)


def test_save_load_round_trip_is_exact(tiny_bert_dir, tmp_path):
    """save_pretrained -> from_pretrained reproduces predictions at atol=0 and stores the config."""
    torch.manual_seed(0)
    cfg = tiny_config(tiny_bert_dir)
    model = CompassNet(cfg.model)
    model(_batch())[0].backward()  # non-initial state is irrelevant; weights are what matter
    model.eval()
    model.save_pretrained(tmp_path / "ck", cfg)
    assert (tmp_path / "ck" / "config.yaml").is_file()
    loaded = CompassNet.from_pretrained(tmp_path / "ck")
    batch = _batch(2)
    assert torch.equal(model.predict(batch).affordance, loaded.predict(batch).affordance)
    assert loaded.experiment.to_dict() == cfg.to_dict()
    # the frozen text backbone is not stored: it reloads from its own path
    from safetensors.torch import load_file

    keys = load_file(str(tmp_path / "ck" / "model.safetensors")).keys()
    assert not any(k.startswith("text_encoder.backbone.") for k in keys)


def test_from_pretrained_rejects_mismatched_weights(tiny_bert_dir, tmp_path):
    """Weights that do not fit the stored config give a ValueError naming the keys."""
    cfg = tiny_config(tiny_bert_dir)
    CompassNet(tiny_model_config(tiny_bert_dir, bcr={"enabled": False})).save_pretrained(tmp_path / "ck", cfg)
    with pytest.raises(ValueError, match="missing"):
        CompassNet.from_pretrained(tmp_path / "ck")
    with pytest.raises(ValueError, match="needs model.safetensors"):
        CompassNet.from_pretrained(tmp_path / "nothing")


def test_heatmap_losses_match_formulas():
    """Focal and dice losses equal the LASO/IAGNet formulas on a hand example."""
    p = torch.tensor([[0.9, 0.2, 0.5]])
    y = torch.tensor([[1.0, 0.0, 0.5]])
    v = torch.ones(1, 3, dtype=torch.bool)
    a, g = 0.25, 2.0
    ref = (
        -a * (1 - p) ** g * y * torch.log(p) - (1 - a) * p**g * (1 - y) * torch.log(1 - p)
    ).mean()
    assert float(focal_loss(p, y, v, a, g)) == pytest.approx(float(ref), rel=1e-5)
    pos = (p * y).sum() / (p + y).sum()
    neg = ((1 - p) * (1 - y)).sum() / (2 - p - y).sum()
    assert float(dice_loss(p, y, v)) == pytest.approx(float(1.5 - pos - neg), rel=1e-4)


def test_parameter_groups_cover_trainable_parameters(tiny_bert_dir):
    """Every trainable parameter is in exactly one optimiser group; BCR has its own group."""
    model = CompassNet(tiny_model_config(tiny_bert_dir))
    groups = model.parameter_groups()
    ids = [id(p) for ps in groups.values() for p in ps]
    assert len(ids) == len(set(ids)) == sum(1 for p in model.parameters() if p.requires_grad)
    assert groups["bcr"] and groups["backbone"] and not groups["text"]
    unfrozen = CompassNet(tiny_model_config(tiny_bert_dir, text={"freeze": False}))
    assert unfrozen.parameter_groups()["text"]


def test_tiny_training_fits_synthetic_scenes(tiny_bert_dir):
    """A few dozen steps on one batch lower the loss (the model can learn; a test that can fail)."""
    torch.manual_seed(0)

    model = CompassNet(tiny_model_config(tiny_bert_dir))
    opt = torch.optim.AdamW(model.parameters(), lr=3e-3)
    batch = _batch(4)
    first = None
    for _ in range(30):
        loss, _ = model(batch)
        first = first if first is not None else float(loss)
        opt.zero_grad()
        loss.backward()
        opt.step()
    assert float(loss) < 0.8 * first


def test_instance_choice_loss_prefers_the_target(tiny_bert_dir):
    """loss.lambda_inst adds a cross-entropy that is low when the target instance has the top logit."""
    torch.manual_seed(0)
    model = CompassNet(tiny_model_config(tiny_bert_dir, loss={"lambda_inst": 1.0}))
    batch = _batch(4)
    out = model._run(batch)
    assert "inst" in model.compute_loss(out, batch)[1]
    target = batch["target_instance"]
    good = torch.full_like(out["logits_i"], -5.0)
    for j, (b, k) in enumerate(zip(out["ib"].batch.tolist(), out["ib"].instance_id.tolist(), strict=True)):
        if int(target[b]) == k:
            good[j] = 5.0
    bad = -good
    assert float(model._instance_choice_loss({**out, "logits_i": good}, batch)) < 0.05
    assert float(model._instance_choice_loss({**out, "logits_i": bad}, batch)) > 1.0


@pytest.mark.parametrize("extra", [{}, MATCH, CATEGORY_MATCH], ids=["paper", "intent_match", "category_match"])
def test_multi_query_batch_equals_one_query_per_row(tiny_bert_dir, extra):
    """SCENE_INDEX batches (encoder once per scene) give the same outputs and loss as repeated scenes."""
    torch.manual_seed(0)
    model = CompassNet(tiny_model_config(tiny_bert_dir, bcr={"tp_hardneg": False}, **extra)).eval()
    scenes = SyntheticScenes(2, seed=5)
    texts = ["I want to cut paper", "something to pour water with", "I want to play music"]
    rows = [dict(scenes[s], text=t) for s in range(2) for t in texts]
    plain = collate_scenes(rows)
    multi = dict(plain, points=plain["points"][::3], instance=plain["instance"][::3],
                 instance_category=plain["instance_category"][::3], scene_index=torch.tensor([0, 0, 0, 1, 1, 1]))
    assert plain["intent_category"].shape == (6,)  # per query, like the text
    a, b = model.predict(plain), model.predict(multi)
    assert torch.allclose(a.affordance, b.affordance, atol=1e-6)
    torch.manual_seed(1)
    la = model(plain)[0]
    torch.manual_seed(1)
    lb = model(multi)[0]
    assert float(la) == pytest.approx(float(lb), rel=1e-5)


def test_intent_match_adds_its_losses_and_shifts_whole_instances(tiny_bert_dir):
    """intent_match adds the match and category losses; its logit shifts every point of an instance alike."""
    torch.manual_seed(0)
    model = CompassNet(tiny_model_config(tiny_bert_dir, **MATCH)).eval()
    batch = _batch(4)
    logs = model(batch)[1]
    assert {"match", "cat"} <= set(logs)
    assert "cat" not in model(dict(batch, instance_category=None, intent_category=None))[1]  # no labels: no term
    out = model._run(batch)
    with torch.no_grad():
        model.match.bias += 3.0
    shifted = model._run(batch)
    ib = out["ib"]
    delta = (shifted["logits_i"] - out["logits_i"])[ib.mask]
    assert torch.allclose(delta, torch.full_like(delta, 3.0), atol=1e-4)


def test_intent_match_choice_loss_prefers_the_target(tiny_bert_dir):
    """The match cross-entropy is low when the target's match logit is top and 'none' wins for negatives."""
    model = CompassNet(tiny_model_config(tiny_bert_dir, **MATCH))
    batch = _batch(4)
    out = model._run(batch)
    target = batch["target_instance"]
    good = torch.tensor([5.0 if int(target[b]) == k else -5.0
                         for b, k in zip(out["ib"].batch.tolist(), out["ib"].instance_id.tolist(), strict=True)])
    assert float(model._choice_loss(good, 0.0, out, batch)) < 0.05
    assert float(model._choice_loss(-good, 0.0, out, batch)) > 1.0


def test_intent_match_category_head_is_not_saved(tiny_bert_dir, tmp_path):
    """The training-only category head stays out of the checkpoint, and the reload predicts the same."""
    torch.manual_seed(0)
    model = CompassNet(tiny_model_config(tiny_bert_dir, **MATCH)).eval()
    model.save_pretrained(tmp_path / "ckpt")
    assert not any(k.startswith("match.category_head.") for k in model.inference_state_dict())
    back = CompassNet.from_pretrained(tmp_path / "ckpt")
    batch = _batch(3)
    assert torch.allclose(model.predict(batch).affordance, back.predict(batch).affordance, atol=1e-6)


def test_category_match_logit_is_the_log_probability_of_the_asked_category(tiny_bert_dir, tmp_path):
    """match_categories: logit_k = a log sum_c p_t(c) p_g(c|k) + b; its heads are saved and reload exactly."""
    import torch.nn.functional as F

    torch.manual_seed(0)
    model = CompassNet(tiny_model_config(tiny_bert_dir, **CATEGORY_MATCH)).eval()
    batch = _batch(3)
    out = model._run(batch)
    ib, m = out["ib"], model.match
    p_t = out["text_category_logits"].softmax(-1)[:, :-1]
    p_g = m.category_head(out["match_emb"]).softmax(-1)
    want = m.log_scale.exp() * (p_t[ib.batch] * p_g).sum(-1).log() + m.bias
    assert torch.allclose(out["match_logits"], want, atol=1e-5)
    assert float(out["match_logits"].max()) <= float(m.bias) + 1e-6  # a log-probability, shifted by b
    # The text classifier learns from intent_category (cross-entropy, "none" the last class).
    logs = model.train()(batch)[1]
    assert "cat" in logs
    ce = F.cross_entropy(model.eval()._run(batch)["text_category_logits"], batch["intent_category"])
    assert float(ce) > 0
    model.save_pretrained(tmp_path / "ckpt")
    saved = model.inference_state_dict()
    assert any(k.startswith("match.category_head.") for k in saved)  # used at inference now
    assert any(k.startswith("match.text_category.") for k in saved)
    back = CompassNet.from_pretrained(tmp_path / "ckpt")
    assert torch.allclose(model.predict(batch).affordance, back.predict(batch).affordance, atol=1e-6)


def test_category_match_follows_the_text_classifier(tiny_bert_dir):
    """The match follows the text classifier's category, and "none" lowers every instance.

    When it names the category instance k is likeliest to be (relative to the other instances), instance
    k gets the top match logit.
    """
    torch.manual_seed(0)
    model = CompassNet(tiny_model_config(tiny_bert_dir, **CATEGORY_MATCH)).eval()
    batch = _batch(2)
    with torch.no_grad():
        out = model._run(batch)
        first = out["ib"].batch == 0
        logp = model.match.category_head(out["match_emb"][first]).log_softmax(-1)  # (K, C)
        for target in range(len(logp)):
            others = torch.cat([logp[:target], logp[target + 1:]]).amax(0)
            klass = int((logp[target] - others).argmax())
            model.match.text_category.weight.zero_()
            model.match.text_category.bias.fill_(-30.0)
            model.match.text_category.bias[klass] = 30.0
            assert int(model._run(batch)["match_logits"][first].argmax()) == target
        model.match.text_category.bias.fill_(-30.0)
        model.match.text_category.bias[len(CATEGORIES)] = 30.0  # "none"
        assert float(model._run(batch)["match_logits"].max()) < float(model.match.bias) - 5.0


def test_instance_level_match_sets_each_instance_top_point(tiny_bert_dir):
    """match_instance_level: every instance's top point logit is its match logit.

    The part map keeps ICI's shape inside the instance (differences between points unchanged).
    """
    torch.manual_seed(0)
    plain = CompassNet(tiny_model_config(tiny_bert_dir, **CATEGORY_MATCH)).eval()
    level = CompassNet(tiny_model_config(
        tiny_bert_dir, head={"intent_match": True, "match_categories": True, "match_instance_level": True})).eval()
    level.load_state_dict(plain.state_dict())
    batch = _batch(3)
    a, b = plain._run(batch), level._run(batch)
    mask = b["ib"].mask
    top = b["logits_i"].masked_fill(~mask, float("-inf")).amax(1)
    assert torch.allclose(top, b["match_logits"], atol=1e-5)
    shift = (a["logits_i"] - b["logits_i"]).masked_fill(~mask, 0.0)
    per_instance = shift.amax(1, keepdim=True)
    assert torch.allclose(shift[mask], per_instance.expand_as(shift)[mask], atol=1e-4)


def test_intent_classifier_warm_start_fits_the_intents(tiny_bert_dir):
    """The warm start fits the text classifier to (text, category) pairs; it needs category matching."""
    torch.manual_seed(0)
    model = CompassNet(tiny_model_config(tiny_bert_dir, **CATEGORY_MATCH))
    texts = ["I want to cut paper", "something to pour water with", "I want to play music", "slice bread"]
    labels = [3, 7, len(CATEGORIES), -1]  # -1: unknown, skipped
    acc = model.warm_start_intent_classifier(texts, labels, steps=100)
    assert acc == 1.0
    with torch.no_grad():
        from compass_perception.model.text_encoder import sentence_embedding

        pred = model.match.text_category(sentence_embedding(*model.text_encoder.raw_features(texts[:3]))).argmax(-1)
    assert pred.tolist() == labels[:3]
    with pytest.raises(ValueError, match="match_categories"):
        CompassNet(tiny_model_config(tiny_bert_dir, **MATCH)).warm_start_intent_classifier(texts, labels)
    with pytest.raises(ValueError, match="no labelled"):
        model.warm_start_intent_classifier(texts[:1], [-1])


def test_intent_classifier_warm_start_weighs_each_text_and_fits_a_frozen_classifier(tiny_bert_dir):
    """Weights decide between conflicting labels; a classifier frozen for training is fitted and stays frozen."""
    torch.manual_seed(0)
    model = CompassNet(tiny_model_config(tiny_bert_dir, **CATEGORY_MATCH))
    model.match.text_category.requires_grad_(False)
    texts, labels = ["cut the paper", "cut the paper"], [3, 7]
    assert model.warm_start_intent_classifier(texts, labels, steps=100, weights=[0.9, 0.1]) == pytest.approx(0.9)
    assert not any(p.requires_grad for p in model.match.text_category.parameters())
    from compass_perception.model.text_encoder import sentence_embedding

    emb = sentence_embedding(*model.text_encoder.raw_features(texts[:1]))
    assert model.match.text_category(emb).argmax(-1).item() == 3
    model.warm_start_intent_classifier(texts, labels, steps=100, weights=[0.1, 0.9])
    assert model.match.text_category(emb).argmax(-1).item() == 7
    with pytest.raises(ValueError, match="one value >= 0 per text"):
        model.warm_start_intent_classifier(texts, labels, weights=[1.0])
    with pytest.raises(ValueError, match="no labelled"):
        model.warm_start_intent_classifier(texts, labels, weights=[0.0, 0.0])
