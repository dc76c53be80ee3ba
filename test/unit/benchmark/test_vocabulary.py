"""Vocabulary invariants, mesh library agreement, and the seen/unseen phrasing partition."""

import re

import numpy as np
import pytest
from compass_perception.benchmark import queries as Q
from compass_perception.benchmark.meshes import BUILDERS, build_object
from compass_perception.benchmark.sampling import sample_surface
from compass_perception.benchmark.vocabulary import (
    AFFORDANCES,
    CATEGORIES,
    CONFUSING_PAIRS,
    NEGATIVE_PURPOSES,
    content_words,
    validate_vocabulary,
)


def _words(s):
    return re.findall(r"[a-z0-9'\-]+", s.lower())


def _purposes(partition):
    out = [p for c in CATEGORIES.values() for pur in c.purposes.values() for p in getattr(pur, partition)]
    return out + list(getattr(NEGATIVE_PURPOSES, partition))


def test_sizes_of_vocabulary():
    assert len(AFFORDANCES) == 16
    assert len(CATEGORIES) >= 40
    assert len(CONFUSING_PAIRS) >= 30
    assert {p.affordance for p in CONFUSING_PAIRS} == set(AFFORDANCES)
    assert len({p.name for p in CONFUSING_PAIRS}) == len(CONFUSING_PAIRS)
    validate_vocabulary()


def test_required_everyday_categories_present():
    need = {"mug", "cup", "bowl", "bottle", "knife", "fork", "spoon", "scissors", "hammer", "screwdriver",
            "wrench", "kettle", "pot", "pan", "sponge", "brush", "chair", "skateboard", "surfboard",
            "bicycle", "motorcycle", "monitor", "laptop", "headphones", "hat", "faucet", "door", "drawer",
            "keyboard", "button"}
    assert need <= set(CATEGORIES)


def test_no_purpose_or_template_names_a_category():
    f = Q.NameLeakFilter()
    for text in _purposes("seen") + _purposes("unseen"):
        assert not f.leaks(text), text
    for d in (Q.ACTION_TEMPLATES, Q.HOLD_TEMPLATES, Q.PREFIXES, Q.SUFFIXES):
        assert set(d) == {"seen", "unseen"}
        for part in d:
            for t in d[part]:
                assert not f.leaks(t), t


def test_unseen_partition_disjoint_from_seen():
    """Unseen verbs, purpose words, templates, prefixes and suffixes never occur in the seen partition."""
    seen, unseen = _purposes("seen"), _purposes("unseen")
    assert {_words(p)[0] for p in seen}.isdisjoint({_words(p)[0] for p in unseen})
    seen_words = {w for p in seen for w in content_words(p)}
    for p in unseen:
        assert not content_words(p) & seen_words, p
    for d in (Q.ACTION_TEMPLATES, Q.HOLD_TEMPLATES):
        assert set(d["seen"]).isdisjoint(d["unseen"])
    assert set(Q.PREFIXES["seen"]) & set(Q.PREFIXES["unseen"]) <= {""}
    assert set(Q.SUFFIXES["seen"]) & set(Q.SUFFIXES["unseen"]) <= {""}


@pytest.mark.parametrize("text,leak", [
    ("Where is the knife?", ["knife"]),
    ("Grab the KNIVES please", ["knives"]),
    ("hand me the push-button", ["push-button"]),
    ("two mugs of tea", ["mugs"]),
    ("I can cut paper", []),  # "can" alone is not a name (only "soda can", "tin can", ...)
    ("a cupboard of things", []),  # whole words only
])
def test_leak_filter_cases(text, leak):
    assert Q.NameLeakFilter().leaks(text) == leak


def test_leak_filter_check_raises():
    with pytest.raises(ValueError, match="names object categories"):
        Q.NameLeakFilter().check("pass me the spatula")


@pytest.mark.parametrize("category", sorted(BUILDERS))
def test_mesh_parts_match_vocabulary_and_are_metric(category):
    """Every builder makes exactly the vocabulary's parts, non-degenerate, resting on z=0, sane size."""
    rng = np.random.default_rng(1)
    a, b = build_object(category, rng), build_object(category, rng)
    assert set(a) == set(CATEGORIES[category].parts)
    for name, m in a.items():
        assert m.areas().sum() > 0, name
    v = np.concatenate([m.v[m.f].reshape(-1, 3) for m in a.values()])
    assert abs(v[:, 2].min()) < 1e-9
    diag = np.linalg.norm(v.max(0) - v.min(0))
    assert 0.03 < diag < 3.5
    vb = np.concatenate([m.v[m.f].reshape(-1, 3) for m in b.values()])
    assert not np.allclose(np.ptp(v, axis=0), np.ptp(vb, axis=0))  # instances differ


def test_sample_surface_is_area_weighted_with_exact_labels():
    from compass_perception.benchmark.meshes import box
    parts = [box(1.0, 1.0, 1.0), box(1.0, 1.0, 1.0, c=(3, 0, 0)).scaled(1.0)]
    big = box(2.0, 2.0, 2.0, c=(10, 0, 0))
    pts, lab = sample_surface([parts[0], big], 5000, np.random.default_rng(0))
    assert np.isclose((lab == 1).mean(), 0.8, atol=0.01)  # area 24 vs 6
    assert (np.abs(pts[lab == 0]).max(axis=1) <= 0.5 + 1e-9).all()
    assert (pts[lab == 1, 0] >= 9 - 1e-9).all()


def test_purposes_are_unique_across_categories():
    """A purpose string belongs to one (category, affordance), so a pair intent names one member."""
    seen: dict[str, str] = {}
    for c in CATEGORIES.values():
        for pur in c.purposes.values():
            for p in pur.seen + pur.unseen:
                assert p not in seen, (p, seen.get(p), c.name)
                seen[p] = c.name


def test_render_partial_labels_instances_and_parts():
    """Ray hits carry the instance and part they hit; points lie on the hit boxes; camera looks down."""
    from compass_perception.benchmark.meshes import box
    from compass_perception.benchmark.render import render_partial

    a = [box(0.1, 0.1, 0.1, (0, 0, 0.05)), box(0.1, 0.1, 0.02, (0, 0, 0.11))]
    b = [box(0.2, 0.1, 0.05, (0.4, 0, 0.025))]
    pv = render_partial([a, b], np.random.default_rng(0), np.array([[0, 0], [0.4, 0]]),
                        np.array([0.08, 0.12]), np.array([0.12, 0.05]))
    assert set(np.unique(pv.instance)) == {0, 1}
    p0 = pv.points[pv.instance == 0]
    assert (np.abs(p0[:, :2]).max(axis=1) <= 0.05 + 1e-4).all() and (p0[:, 2] <= 0.12 + 1e-4).all()
    top = pv.points[(pv.instance == 0) & (pv.part == 1)]
    assert len(top) > 0 and (top[:, 2] >= 0.1 - 1e-4).all()
    assert pv.camera[2, 3] > 0.12 and pv.camera[:3, 2][2] < 0  # above the table, optical axis downwards
