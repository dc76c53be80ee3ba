"""Shape-profile prior: outline features, its fit, and how it joins category-factorised matching."""

import math

import numpy as np
import pytest
import torch
from compass_perception.model.modeling_compassnet import CompassNet
from compass_perception.model.shape_prior import N_FEATURES, ShapePrior, profile_descriptor, profile_descriptors
from compassnet_helpers import collate_scenes, synthetic_sample, tiny_config

CATEGORY_MATCH = {"head": {"intent_match": True, "match_categories": True}, "loss": {"lambda_cat": 0.5}}


def _tool(rng, head_width: float, n: int = 600) -> np.ndarray:
    """A flat tool lying on the table along x: a 12 cm handle 2 cm wide, then a 6 cm head `head_width` wide."""
    x = rng.uniform(0, 0.18, n)
    half = np.where(x > 0.12, head_width, 0.02) / 2
    y = rng.uniform(-1, 1, n) * half
    z = rng.uniform(0, 0.01, n)
    return np.stack([x, y, z], 1)


def _turn(points: np.ndarray, yaw: float, shift) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    return points @ np.array([[c, s, 0], [-s, c, 0], [0, 0, 1]]) + np.asarray(shift)


def test_profile_ignores_heading_position_and_which_end_points_forward():
    rng = np.random.default_rng(0)
    tool = _tool(rng, 0.05)
    base = profile_descriptor(torch.tensor(tool, dtype=torch.float32))
    assert base.shape == (N_FEATURES,) and torch.isfinite(base).all()
    for yaw, shift in [(0.7, (0.3, -0.2, 0.0)), (math.pi, (0, 0, 0.5)), (2.0, (-1.0, 1.0, 0.1))]:
        moved = profile_descriptor(torch.tensor(_turn(tool, yaw, shift), dtype=torch.float32))
        assert torch.allclose(moved, base, atol=0.03), (yaw, shift)


def test_profile_tells_a_wide_headed_tool_from_a_straight_one():
    rng = np.random.default_rng(1)
    wide = profile_descriptor(torch.tensor(_tool(rng, 0.06), dtype=torch.float32))
    straight = profile_descriptor(torch.tensor(_tool(rng, 0.02), dtype=torch.float32))
    assert (wide - straight).abs().max() > 0.3
    assert torch.equal(profile_descriptor(torch.zeros(3, 3)), torch.zeros(N_FEATURES))  # too few points


def test_padded_instances_give_the_rows_of_their_own_points():
    rng = np.random.default_rng(2)
    a, b = _tool(rng, 0.06, 300), _tool(rng, 0.02, 200)
    pts = torch.zeros(2, 300, 3)
    pts[0], pts[1, :200] = torch.tensor(a), torch.tensor(b)
    mask = torch.zeros(2, 300, dtype=torch.bool)
    mask[0], mask[1, :200] = True, True
    rows = profile_descriptors(pts, mask)
    assert torch.allclose(rows[1], profile_descriptor(torch.tensor(b, dtype=torch.float32)))


def test_fit_separates_two_outlines_and_is_seeded():
    rng = np.random.default_rng(3)
    feats = torch.stack([profile_descriptor(torch.tensor(_turn(_tool(rng, w), rng.uniform(0, 6), (0, 0, 0)),
                                                          dtype=torch.float32))
                         for w in [0.06] * 20 + [0.02] * 20])
    labels = torch.tensor([0] * 20 + [1] * 20)
    one, two = ShapePrior(3), ShapePrior(3)
    assert one.fit(feats, labels, steps=200, seed=5) == 1.0
    two.fit(feats, labels, steps=200, seed=5)
    assert torch.allclose(one.log_probs_of(feats), two.log_probs_of(feats))
    with pytest.raises(ValueError, match="features"):
        one.fit(feats[:, :3], labels)


def test_shape_prior_needs_category_matching_and_a_non_negative_weight(tiny_bert_dir):
    with pytest.raises(ValueError, match="shape_prior"):
        tiny_config(tiny_bert_dir, head={"shape_prior": 1.0})
    with pytest.raises(ValueError, match="shape_prior"):
        tiny_config(tiny_bert_dir, head={"intent_match": True, "match_categories": True, "shape_prior": -1.0})


def test_the_prior_multiplies_the_category_head_and_round_trips(tiny_bert_dir, tmp_path):
    """With weight w, p_geom = softmax(log p_head + w log p_prior); saved and loaded with the checkpoint."""
    torch.manual_seed(0)
    plain = CompassNet(tiny_config(tiny_bert_dir, **CATEGORY_MATCH).model).eval()
    cfg = tiny_config(tiny_bert_dir, head={"intent_match": True, "match_categories": True, "shape_prior": 2.0},
                      loss={"lambda_cat": 0.5})
    model = CompassNet(cfg.model).eval()
    model.load_state_dict(plain.state_dict(), strict=False)
    assert not any(p.requires_grad for p in model.match.shape_prior.parameters())  # compass-train leaves it
    torch.nn.init.normal_(model.match.shape_prior.net[-1].bias, std=3.0)
    batch = collate_scenes([synthetic_sample(np.random.default_rng(k)) for k in range(2)])
    with torch.no_grad():
        out_plain, out = plain._run(batch), model._run(batch)
        ib = out["ib"]
        metric = ib.gather(batch["points"])
        head = plain.match.category_head(out_plain["match_emb"]).log_softmax(-1)
        prior = model.match.shape_prior(metric, ib.mask)
        want = (head + 2.0 * prior).softmax(-1)
        got = model.match.category_probabilities(out["match_emb"], metric, ib.mask)
    assert torch.allclose(got, want, atol=1e-6)
    assert not torch.allclose(out["match_logits"], out_plain["match_logits"])
    model.save_pretrained(tmp_path / "ck", cfg)
    again = CompassNet.from_pretrained(tmp_path / "ck")
    with torch.no_grad():
        assert torch.allclose(again._run(batch)["match_logits"], out["match_logits"], atol=1e-6)
