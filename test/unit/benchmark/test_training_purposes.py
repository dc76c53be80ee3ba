"""Training-only and calibration-only purposes, and the Rephraser and Retemplater that feed them on.

vocabulary.EXTRA_PURPOSES and MORE_PURPOSES (training), CALIBRATION_PURPOSES (compass-eval --calibration-purposes).
"""

import numpy as np
import pytest
from compass_perception.benchmark import queries as Q
from compass_perception.benchmark import vocabulary as V
from compass_perception.benchmark.dataset import (
    CompassDataset,
    Rephraser,
    Retemplater,
    calibration_purposes,
    query_intents,
)
from compass_perception.benchmark.queries import NameLeakFilter
from compass_perception.training.multiquery import CompositionQueries


def _unseen():
    out = [p for c in V.CATEGORIES.values() for pur in c.purposes.values() for p in pur.unseen]
    return out + list(V.NEGATIVE_PURPOSES.unseen)


def test_every_list_has_training_purposes_and_none_names_a_category():
    """Each (category, affordance) with purposes gets >= 10 more; the negatives >= 30; no category name."""
    keys = {(c.name, a) for c in V.CATEGORIES.values() for a in c.purposes}
    assert set(V.EXTRA_PURPOSES) == keys
    assert min(len(v) for v in V.EXTRA_PURPOSES.values()) >= 10
    assert len(V.EXTRA_NEGATIVE_PURPOSES) >= 30
    leak = NameLeakFilter()
    for p in [p for v in V.EXTRA_PURPOSES.values() for p in v] + list(V.EXTRA_NEGATIVE_PURPOSES):
        assert not leak.leaks(p), p


def _training_only():
    return [p for _, extra, negative in V.training_purpose_rounds() for p in [*(p for v in extra.values() for p in v),
                                                                             *negative]]


def test_the_second_round_covers_every_list_without_repeating_the_first():
    """training_purposes_2.json: >= 5 more for every list with purposes, >= 30 negatives, no category name."""
    keys = {(c.name, a) for c in V.CATEGORIES.values() for a in c.purposes}
    assert set(V.MORE_PURPOSES) == keys
    assert min(len(v) for v in V.MORE_PURPOSES.values()) >= 5 and len(V.MORE_NEGATIVE_PURPOSES) >= 30
    everything = _training_only()
    assert len(everything) == len(set(everything))  # no repeats within or across the rounds
    leak = NameLeakFilter()
    assert not [p for p in everything if leak.leaks(p)]


def test_training_purposes_share_no_word_or_stem_with_an_unseen_purpose():
    """test_unseen stays held out: no training-only purpose uses an unseen purpose's words (stems too)."""
    stems = {V.word_stem(w) for p in _unseen() for w in V.content_words(p)}
    for p in _training_only():
        assert not {V.word_stem(w) for w in V.content_words(p)} & stems, p
    assert V.word_stem("slices") == V.word_stem("slice") == V.word_stem("slicing")


def test_validation_refuses_a_training_purpose_with_an_unseen_word(monkeypatch):
    """_validate_training_purposes names the list, the purpose and the shared word."""
    word = sorted(V.content_words(V.CATEGORIES["knife"].purposes["cut"].unseen[0]))[0]
    bad = dict(V.EXTRA_PURPOSES)
    bad[("knife", "cut")] = (*bad[("knife", "cut")], f"quickly {word} everything")
    monkeypatch.setattr(V, "EXTRA_PURPOSES", bad)
    with pytest.raises(ValueError, match=rf"knife:cut: .*shares \['{word}'\] with an unseen purpose"):
        V.validate_vocabulary()
    monkeypatch.setattr(V, "EXTRA_PURPOSES", {("knife", "ride"): ("go fast",)})
    with pytest.raises(ValueError, match="knife:ride is no"):
        V.validate_vocabulary()
    monkeypatch.undo()
    again = dict(V.MORE_PURPOSES)  # the second round may not repeat the first
    again[("knife", "cut")] = (*again[("knife", "cut")], V.EXTRA_PURPOSES[("knife", "cut")][0])
    monkeypatch.setattr(V, "MORE_PURPOSES", again)
    with pytest.raises(ValueError, match=r"training_purposes_2\.json: knife:cut: .* is already a purpose"):
        V.validate_vocabulary()
    monkeypatch.undo()
    trained = dict(V.CALIBRATION_PURPOSES)  # a calibration purpose may not be one training reads
    trained[("knife", "cut")] = (V.MORE_PURPOSES[("knife", "cut")][0],)
    monkeypatch.setattr(V, "CALIBRATION_PURPOSES", trained)
    with pytest.raises(ValueError, match=r"calibration_purposes\.json: knife:cut: .* is already a purpose"):
        V.validate_vocabulary()


def test_calibration_purposes_are_new_and_name_no_category():
    """calibration_purposes.json: nearly every list, >= 30 negatives, none trained on, named, or unseen-stemmed."""
    keys = {(c.name, a) for c in V.CATEGORIES.values() for a in c.purposes}
    assert set(V.CALIBRATION_PURPOSES) <= keys and len(V.CALIBRATION_PURPOSES) >= len(keys) - 2
    assert len(V.CALIBRATION_NEGATIVE_PURPOSES) >= 30
    cal = [p for v in V.CALIBRATION_PURPOSES.values() for p in v] + list(V.CALIBRATION_NEGATIVE_PURPOSES)
    assert len(cal) == len(set(cal)) and not set(cal) & set(_training_only())
    leak = NameLeakFilter()
    stems = {V.word_stem(w) for p in _unseen() for w in V.content_words(p)}
    assert not [p for p in cal if leak.leaks(p) or {V.word_stem(w) for w in V.content_words(p)} & stems]


def test_rephraser_swaps_the_purpose_within_its_list_only():
    """A seen purpose becomes one of its list's (seen + extra); template, labels and unseen ones stay."""
    knife = V.CATEGORIES["knife"].purposes["cut"]
    pool = set(knife.seen) | set(V.EXTRA_PURPOSES[("knife", "cut")])
    q = {"text": f"Hey, I want to {knife.seen[0]}. Thanks.", "purpose": knife.seen[0], "target_instance": 1,
         "kind": "positive", "target_category": "knife"}
    r, rng = Rephraser(), np.random.default_rng(0)
    got = [r(q, rng) for _ in range(400)]
    assert {g["purpose"] for g in got} == pool  # every one drawn, none from elsewhere
    for g in got:
        assert g["text"] == f"Hey, I want to {g['purpose']}. Thanks." and g["target_instance"] == 1
    unseen = {**q, "text": f"I want to {knife.unseen[0]}.", "purpose": knife.unseen[0]}
    assert r(unseen, rng) is unseen
    neg = {"text": f"I want to {V.NEGATIVE_PURPOSES.seen[0]}.", "purpose": V.NEGATIVE_PURPOSES.seen[0]}
    negatives = set(V.NEGATIVE_PURPOSES.seen) | set(V.EXTRA_NEGATIVE_PURPOSES)
    assert {r(neg, rng)["purpose"] for _ in range(600)} == negatives
    held = calibration_purposes(0)
    assert not {r2 for p in Rephraser(exclude=held).pool.values() for r2 in p} & held
    more = Rephraser(more=True)  # train.more_purposes: the first round, then the second, in that order
    first, second = V.EXTRA_PURPOSES[("knife", "cut")], V.MORE_PURPOSES[("knife", "cut")]
    assert more.pool[knife.seen[0]] == (*knife.seen, *first, *second)
    assert more.pool[V.NEGATIVE_PURPOSES.seen[0]][-1] == V.MORE_NEGATIVE_PURPOSES[-1]
    assert r.pool[knife.seen[0]] == (*knife.seen, *V.EXTRA_PURPOSES[("knife", "cut")])


def test_datasets_rephrase_training_queries_and_the_warm_start_reads_variants(tiny_dir):
    """With a rephraser the texts of a split vary by epoch, labels do not; intents() adds 2 variants a query."""
    plain = CompassDataset(tiny_dir, "train", points_per_object=16)
    ds = CompassDataset(tiny_dir, "train", points_per_object=16, rephraser=Rephraser())
    changed = 0
    for i in range(min(len(ds), 40)):
        a, b = plain[i], ds[i]
        assert a["target_instance"] == b["target_instance"] and a["intent_category"] == b["intent_category"]
        changed += a["text"] != b["text"]
    assert changed > 20
    texts, labels = ds.intents()
    assert len(texts) == 3 * len(plain) and len(set(texts)) > len(set(plain.intents()[0]))
    assert query_intents(plain.queries) == plain.intents()
    mq = CompositionQueries(tiny_dir, "train", points_per_object=16, queries=3, rephraser=Rephraser())
    assert len(mq.intents()[0]) == 3 * len(CompositionQueries(tiny_dir, "train", 16, 3).intents()[0])
    # n_queries counts the queries, not the rephrasings intents() adds
    assert mq.n_queries == len(plain) == ds.n_queries and len(mq.intents()[0]) == 3 * mq.n_queries
    item = mq[0]
    assert len(item["text"]) == len(item["target_instance"])


def test_retemplater_rephrases_in_the_calibration_partition_keeping_purpose_and_labels(tiny_dir):
    """Every val query gets a calibration template of its own style around its own purpose, reproducibly."""
    plain = CompassDataset(tiny_dir, "val", points_per_object=16)
    ds = CompassDataset(tiny_dir, "val", points_per_object=16, rephraser=Retemplater())
    styles = set()
    for i in range(len(ds)):
        q, a, b = plain.queries[i], plain[i], ds[i]
        assert (a["target_instance"], a["intent_category"], a["negative"]) == (
            b["target_instance"], b["intent_category"], b["negative"])
        np.testing.assert_array_equal(a["affordance"], b["affordance"])
        templates = (Q.HOLD_TEMPLATES if q["style"] == "hold" else Q.ACTION_TEMPLATES)["calibration"]
        bodies = [t.format(p=q["purpose"]) for t in templates]
        assert any(body in b["text"] or body[0].lower() + body[1:] in b["text"] for body in bodies), b["text"]
        assert b["text"] == ds[i]["text"]  # the same text every time the sample is read
        styles.add(q["style"])
    assert styles == {"action", "hold"}
    with pytest.raises(ValueError, match="unknown phrasing partition"):
        Retemplater("novel")


def test_retemplater_with_purposes_swaps_in_a_calibration_purpose_of_the_same_list(tiny_dir):
    """--calibration-purposes: a seen purpose becomes a calibration-only one of its list; labels kept."""
    plain = CompassDataset(tiny_dir, "val", points_per_object=16)
    ds = CompassDataset(tiny_dir, "val", points_per_object=16, rephraser=Retemplater(purposes=True))
    lists = {p: V.CALIBRATION_PURPOSES.get((c.name, a), ()) for c in V.CATEGORIES.values()
             for a, pur in c.purposes.items() for p in pur.seen}
    lists.update(dict.fromkeys(V.NEGATIVE_PURPOSES.seen, V.CALIBRATION_NEGATIVE_PURPOSES))
    swapped = 0
    for i in range(len(ds)):
        q, a, b = plain.queries[i], plain[i], ds[i]
        assert (a["target_instance"], a["intent_category"], a["negative"]) == (
            b["target_instance"], b["intent_category"], b["negative"])
        new = [p for p in lists.get(q["purpose"], ()) if p in b["text"]]
        swapped += bool(new)
        assert new or not lists.get(q["purpose"]) or q["purpose"] in b["text"], b["text"]
        assert b["text"] == ds[i]["text"]
    assert swapped > len(ds) // 2
    # without purposes the purpose stays (--calibration-templates), and the template draw comes first either
    # way, so both rewrites of a query share its calibration template
    for q in plain.queries:
        kept, swapped_q = Retemplater()(q), Retemplater(purposes=True)(q)
        assert kept["purpose"] == q["purpose"] and q["purpose"] in kept["text"], kept["text"]
        assert kept["template"] == swapped_q["template"] and kept["partition"] == "calibration"
    knife = V.CATEGORIES["knife"].purposes["cut"].seen[0]
    got = Retemplater(purposes=True)({"id": "q1", "style": "action", "purpose": knife, "text": ""})
    assert got["purpose"] in V.CALIBRATION_PURPOSES[("knife", "cut")] and got["purpose"] in got["text"]


def test_rephraser_with_templates_draws_seen_and_training_templates_only():
    """train.extra_templates: a seen query gets a seen or training-only template of its style, labels kept."""
    knife = V.CATEGORIES["knife"].purposes["cut"]
    q = {"id": "q1", "text": f"I want to {knife.seen[0]}.", "purpose": knife.seen[0], "target_instance": 1,
         "partition": "seen", "style": "action"}
    r, rng = Rephraser(templates=True), np.random.default_rng(0)
    got = [r(q, rng) for _ in range(600)]
    allowed = set(Q.ACTION_TEMPLATES["seen"]) | set(Q.TRAINING_TEMPLATES["action"])
    assert {g["template"] for g in got} == allowed  # every one drawn, none from unseen or calibration
    for g in got:
        assert g["target_instance"] == 1 and g["template"].format(p=g["purpose"])[1:] in g["text"]
    hold = {**q, "style": "hold", "text": f"To {knife.seen[0]}, where do I grab it?"}
    assert {r(hold, rng)["template"] for _ in range(300)} == set(Q.HOLD_TEMPLATES["seen"]) | set(
        Q.TRAINING_TEMPLATES["hold"])
    assert r({**q, "partition": "unseen"}, rng).get("template") is None  # not re-rendered
    assert Rephraser()(q, np.random.default_rng(0)) == Rephraser()(q, np.random.default_rng(0))


def test_training_templates_are_new_and_keep_the_unseen_and_calibration_words_out():
    """No training-only template is a split's or uses an unseen or calibration template word the seen lack."""

    def stems(templates):
        return {V.word_stem(w) for t in templates for w in V.content_words(t.replace("{p}", ""))}

    every = {t for d in (Q.ACTION_TEMPLATES, Q.HOLD_TEMPLATES) for part in d.values() for t in part}
    seen = stems(Q.ACTION_TEMPLATES["seen"] + Q.HOLD_TEMPLATES["seen"])
    held = stems([t for d in (Q.ACTION_TEMPLATES, Q.HOLD_TEMPLATES) for k in ("unseen", "calibration") for t in d[k]])
    leak = NameLeakFilter()
    for templates in Q.TRAINING_TEMPLATES.values():
        for t in templates:
            assert "{p}" in t and t not in every and not leak.leaks(t), t
            assert not (stems([t]) & held) - seen, t
