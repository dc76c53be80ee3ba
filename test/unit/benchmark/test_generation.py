"""Generated benchmark: on-disk contract, determinism, splits, queries, soft GT, Dataset and CLI."""

import json

import numpy as np
import pytest
from compass_perception.benchmark.cli import main, stats
from compass_perception.benchmark.dataset import (
    PERCEIVED_TABLE_BAND,
    BenchmarkDir,
    CompassDataset,
    collate,
    perceived_subset,
    read_jsonl,
)
from compass_perception.benchmark.generate import SIZES, SPLITS, Plan, build_composition, generate
from compass_perception.benchmark.queries import NameLeakFilter
from compass_perception.benchmark.vocabulary import CATEGORIES, PAIRS_BY_NAME


def test_on_disk_contract(tiny_dir):
    m = json.loads((tiny_dir / "manifest.json").read_text())
    assert m["format_version"] == 1 and m["seed"] == 0 and m["size"] == "tiny"
    cats = json.loads((tiny_dir / "categories.json").read_text())
    assert len(cats["categories"]) == len(CATEGORIES) and all(c["names"] for c in cats["categories"])
    comps = read_jsonl(tiny_dir / "compositions.jsonl")
    qs = read_jsonl(tiny_dir / "queries.jsonl")
    assert m["counts"]["compositions"] == len(comps) and m["counts"]["queries"] == len(qs)
    for c in comps:
        assert {"id", "split", "pair", "instances"} <= set(c)
        assert 2 <= len(c["instances"]) <= 4
        assert all("category" in i for i in c["instances"])
    for q in qs:
        assert {"id", "composition", "split", "text", "affordance", "target_instance", "kind"} <= set(q)
        assert q["kind"] in ("positive", "negative")
    for s in m["shards"]:
        assert (tiny_dir / s).exists()


def test_every_query_is_leak_free(tiny_dir):
    """The name-leak filter over the stored lexicon finds nothing in any query of the dataset."""
    from compass_perception.benchmark.queries import _plural_forms
    cats = json.loads((tiny_dir / "categories.json").read_text())
    lex = {f: c["name"] for c in cats["categories"] for n in c["names"] for f in _plural_forms(n.lower())}
    f = NameLeakFilter(lex)
    for q in read_jsonl(tiny_dir / "queries.jsonl"):
        assert not f.leaks(q["text"]), q


def test_queries_have_unique_correct_targets(tiny_dir):
    comps = {c["id"]: c for c in read_jsonl(tiny_dir / "compositions.jsonl")}
    qs = read_jsonl(tiny_dir / "queries.jsonl")
    neg = 0
    for q in qs:
        c = comps[q["composition"]]
        present = [i["category"] for i in c["instances"]]
        assert len(set(present)) == len(present)
        if q["kind"] == "negative":
            neg += 1
            assert q["target_instance"] == -1 and q["region"] == -1
            assert all(q["affordance"] not in CATEGORIES[p].affordances for p in present)
            continue
        tgt = c["instances"][q["target_instance"]]["category"]
        assert tgt == q["target_category"]
        reg = c["regions"][q["region"]]
        assert reg["instance"] == q["target_instance"] and reg["affordance"] == q["affordance"]
        assert q["affordance"] in CATEGORIES[tgt].affordances
        if q["style"] == "hold":
            assert q["affordance"] == CATEGORIES[tgt].hold_affordance
        if q["source"] == "pair":
            pair = PAIRS_BY_NAME[q["pair"]]
            assert tgt in (pair.a, pair.b)
            # distractors never afford the pair's affordance
            for i in c["instances"]:
                if i["role"] == "distractor":
                    assert pair.affordance not in CATEGORIES[i["category"]].affordances
        if q["source"] == "distractor":
            others = [p for k, p in enumerate(present) if k != q["target_instance"]]
            assert all(q["purpose"] not in sum((list(getattr(pp, q["partition"])) for pp in
                                                CATEGORIES[o].purposes.values()), []) for o in others)
    assert neg / len(qs) >= 0.10


def test_splits_disjoint_and_phrasing_partitions(tiny_dir):
    comps = read_jsonl(tiny_dir / "compositions.jsonl")
    qs = read_jsonl(tiny_dir / "queries.jsonl")
    ids = {s: {c["id"] for c in comps if c["split"] == s} for s in SPLITS}
    assert all(ids[s] for s in SPLITS)
    for a in SPLITS:
        for b in SPLITS:
            if a < b:
                assert not ids[a] & ids[b]
    split_of = {c["id"]: c["split"] for c in comps}
    for q in qs:
        assert q["split"] == split_of[q["composition"]]
        assert q["partition"] == ("unseen" if q["split"] == "test_unseen" else "seen")
    train_templates = {q["template"] for q in qs if q["split"] == "train"}
    train_purposes = {q["purpose"] for q in qs if q["split"] == "train"}
    for q in qs:
        if q["split"] == "test_unseen":
            assert q["template"] not in train_templates and q["purpose"] not in train_purposes


def test_deterministic_and_worker_independent(tmp_path):
    plan = Plan(index=3, seed=5, pair="knife-scissors:cut", split="train")
    cfg = SIZES["tiny"]
    a1, r1, q1, _ = build_composition(plan, cfg)
    a2, r2, q2, _ = build_composition(plan, cfg)
    assert r1 == r2 and q1 == q2
    for k in a1:
        np.testing.assert_array_equal(a1[k], a2[k])
    m1 = generate("tiny", 1, tmp_path / "w1", workers=1, progress=False, compositions=6)
    m2 = generate("tiny", 1, tmp_path / "w2", workers=2, progress=False, compositions=6)
    assert m1["counts"] == m2["counts"]
    assert (tmp_path / "w1/queries.jsonl").read_text() == (tmp_path / "w2/queries.jsonl").read_text()
    assert (tmp_path / "w1/compositions.jsonl").read_text() == (tmp_path / "w2/compositions.jsonl").read_text()


def test_soft_gt_is_one_on_part_and_decays(tiny_dir):
    from compass_perception.benchmark.dataset import BenchmarkDir
    b = BenchmarkDir(tiny_dir)
    soft = 0
    for cid, c in list(b.compositions.items())[:10]:
        arr = b.arrays(cid)
        assert arr["points"].dtype == np.float16 and arr["gt"].shape == (len(c["regions"]), len(arr["points"]))
        for r, reg in enumerate(c["regions"]):
            parts = [c["instances"][reg["instance"]]["parts"].index(p) for p in reg["parts"]]
            on = (arr["instance"] == reg["instance"]) & np.isin(arr["part"], parts)
            g = arr["gt"][r].astype(np.float32)
            assert (g[on] == 1).all()
            assert (g[arr["instance"] != reg["instance"]] == 0).all()
            assert ((g >= 0) & (g <= 1)).all()
            soft += int(((g > 0) & (g < 1)).sum())
        assert arr["pv_points"].shape[0] == arr["pv_gt"].shape[1] > 0
        assert (arr["points"][:, 2] >= -1e-3).all()
    assert soft > 0  # a soft band exists around the parts


def test_soft_labels_formula():
    """G = exp(-d^2 / 2 sigma^2) within 3 sigma, 0 beyond, 1 on the region."""
    from compass_perception.benchmark.meshes import box
    from compass_perception.benchmark.sampling import soft_labels
    region = box(1.0, 1.0, 1.0)  # faces at x = +-0.5
    sigma = 0.01
    pts = np.array([[0.5 + d, 0, 0] for d in (0.0, sigma, 2 * sigma, 3.5 * sigma)])
    g = soft_labels(region, pts, np.array([True, False, False, False]), sigma)
    np.testing.assert_allclose(g, [1.0, np.exp(-0.5), np.exp(-2.0), 0.0], atol=1e-5)


def test_dataset_samples_and_collate(tiny_dir):
    ds = CompassDataset(tiny_dir, "train", points_per_object=128, seed=0)
    assert len(ds) > 0
    s = ds[0]
    k = len(np.unique(s["instance"]))
    assert s["points"].shape == (128 * k, 3) and s["points"].dtype == np.float32
    assert s["instance"].dtype == np.int64 and s["affordance"].dtype == np.float32
    assert set(s) >= {"text", "target_instance", "negative", "affordance_name", "query_id", "composition_id", "pair"}
    again = ds[0]
    np.testing.assert_array_equal(s["points"], again["points"])
    ds.set_epoch(1)
    assert not np.array_equal(ds[0]["points"], s["points"])
    pos = next(i for i in range(len(ds)) if not ds.queries[i]["kind"] == "negative")
    negi = next(i for i in range(len(ds)) if ds.queries[i]["kind"] == "negative")
    assert ds[pos]["affordance"].max() == 1.0
    assert (ds[pos]["affordance"][ds[pos]["instance"] != ds[pos]["target_instance"]] == 0).all()
    assert ds[negi]["affordance"].max() == 0.0 and ds[negi]["target_instance"] == -1 and ds[negi]["negative"]
    pv = CompassDataset(tiny_dir, "train", points_per_object=128, view="partial")
    ps = pv[pos]
    assert len(ps["points"]) <= len(np.unique(ps["instance"])) * 128
    batch = collate([ds[0], pv[pos], ds[negi]])
    n = batch["points"].shape[1]
    assert batch["points"].shape == (3, n, 3) and batch["instance"].shape == (3, n)
    assert batch["lengths"].tolist()[0] == len(ds[0]["points"])
    m = batch["lengths"][1]
    assert (batch["instance"][1, m:] == -1).all() and (batch["affordance"][1, m:] == 0).all()
    assert batch["negative"].tolist() == [ds[0]["negative"], False, True]
    assert batch["text"][2] == ds[negi]["text"]
    # instance_category: the composition's category of each instance id, padded with -1
    from compass_perception.benchmark.vocabulary import CATEGORIES
    comp = ds.bench.compositions[ds.queries[0]["composition"]]
    names = list(CATEGORIES)
    by_slot = {i["slot"]: i["category"] for i in comp["instances"]}
    assert [names[c] for c in s["instance_category"]] == [by_slot[k] for k in range(len(by_slot))]
    assert batch["instance_category"].shape[0] == 3 and (batch["instance_category"][0, : k] >= 0).all()
    # intent_category: the target's category (positives), the absent category a negative's purpose
    # belongs to, else len(CATEGORIES) ("none"); intents() lists them for the whole split
    assert names[ds[pos]["intent_category"]] == ds.queries[pos]["target_category"]
    want = ds.queries[negi]["purpose_category"]
    assert ds[negi]["intent_category"] == (names.index(want) if want else len(names))
    assert batch["intent_category"].tolist() == [ds[0]["intent_category"], ds[pos]["intent_category"],
                                                 ds[negi]["intent_category"]]
    texts, labels = ds.intents()
    assert len(texts) == len(ds) and texts[pos] == ds.queries[pos]["text"] and labels[pos] == ds[pos]["intent_category"]
    assert len(names) in labels or all(q["purpose_category"] for q in ds.queries if q["kind"] == "negative")


def test_perceived_subset_drops_the_table_band_and_flying_pixels():
    """What the perception stage removes goes: points within the table band, a point far off its object."""
    rng = np.random.default_rng(0)
    body = rng.uniform([0, 0, 0.01], [0.05, 0.05, 0.06], size=(300, 3))
    band = np.c_[rng.uniform(0, 0.05, size=(40, 2)), rng.uniform(-0.01, PERCEIVED_TABLE_BAND * 0.9, size=40)]
    flying = np.array([[0.025, 0.025, 0.3]])
    flat = np.c_[rng.uniform(0.2, 0.3, size=(50, 2)), np.full(50, 0.001)]  # an object seen only within the band
    pts = np.concatenate([body, band, flying, flat])
    inst = np.r_[np.zeros(341, np.int64), np.ones(50, np.int64)]
    keep = perceived_subset(pts, inst)
    kept = set(keep.tolist())
    assert 340 not in kept and not kept & set(range(300, 340))  # the flying pixel and the band
    assert len(kept & set(range(300))) > 290  # the object itself stays
    assert set(range(341, 391)) <= kept  # nothing of it lies above the band: it keeps its points


def test_perceived_view_is_a_subset_of_the_partial_view(tiny_dir):
    """view="perceived" draws from the partial view's points minus what perceived_subset drops, reproducibly."""
    bench = BenchmarkDir(tiny_dir)
    cid = next(iter(bench.compositions))
    pts, inst, gt = bench.view(cid, "partial")
    qp, qi, qg = bench.view(cid, "perceived")
    sub = perceived_subset(pts, inst)
    np.testing.assert_array_equal(qp, pts[sub])
    np.testing.assert_array_equal(qg, gt[:, sub])
    assert (qp[:, 2] >= PERCEIVED_TABLE_BAND).mean() > 0.99 and set(np.unique(qi)) == set(np.unique(inst))
    ds = CompassDataset(tiny_dir, "train", points_per_object=None, view="perceived")
    s = ds[0]
    full = bench.view(ds.queries[0]["composition"], "perceived")[0]
    assert len(s["points"]) == len(full)
    with pytest.raises(ValueError, match="unknown view"):
        bench.view(cid, "side")


def test_dataset_bad_args(tiny_dir, tmp_path):
    with pytest.raises(ValueError, match="unknown split"):
        CompassDataset(tiny_dir, "testing")
    with pytest.raises(ValueError, match="unknown view"):
        CompassDataset(tiny_dir, "train", view="side")
    with pytest.raises(ValueError, match="no manifest"):
        CompassDataset(tmp_path, "train")


def test_cli_stats_and_show(tiny_dir, tmp_path, capsys):
    assert main(["stats", str(tiny_dir), "--json"]) == 0
    st = json.loads(capsys.readouterr().out)
    assert st == {**st, **{k: stats(tiny_dir)[k] for k in ("compositions", "queries", "negatives", "pairs")}}
    assert st["affordances"] == 16 and set(st["splits"]) == set(SPLITS)
    png = tmp_path / "q.png"
    assert main(["show", str(tiny_dir), "--query", "q0000000", "--out", str(png)]) == 0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert main(["show", str(tiny_dir), "--query", "nope", "--out", str(png)]) == 2
    with pytest.raises(SystemExit):
        main(["generate", "--size", "huge", "--out", str(tmp_path / "x")])


def test_generate_refuses_foreign_dir(tmp_path):
    (tmp_path / "keep.txt").write_text("x")
    with pytest.raises(ValueError, match="refusing to overwrite"):
        generate("tiny", 0, tmp_path, workers=1, progress=False, compositions=2)


@pytest.mark.parametrize("size", ["tiny", "small", "full"])
def test_generated_data_dirs_are_leak_free(size):
    """Every query of a size generated into the repository's data/ (when present) passes the leak filter."""
    from pathlib import Path

    root = Path(__file__).resolve().parents[3] / "data" / size
    if not (root / "queries.jsonl").exists():
        pytest.skip(f"{root} not generated (compass-dataset generate --size {size} --seed 0 --out data/{size})")
    cats = json.loads((root / "categories.json").read_text())
    from compass_perception.benchmark.queries import _plural_forms
    lex = {f: c["name"] for c in cats["categories"] for n in c["names"] for f in _plural_forms(n.lower())}
    f = NameLeakFilter(lex)
    bad = [q["text"] for q in read_jsonl(root / "queries.jsonl") if f.leaks(q["text"])]
    assert not bad, bad[:5]


def _moved_by_split(plain, other) -> dict[str, list[bool]]:
    """Per split, for each composition of benchmark `plain`: whether benchmark `other` stores other arrays."""
    a, b = BenchmarkDir(plain), BenchmarkDir(other)
    moved: dict[str, list[bool]] = {}
    for c in read_jsonl(plain / "compositions.jsonl"):
        pa, pb = a.arrays(c["id"]), b.arrays(c["id"])
        moved.setdefault(c["split"], []).append(not all(np.array_equal(pa[k], pb[k]) for k in pa))
    return moved


def test_shape_jitter_deforms_train_only(tmp_path):
    """--shape-jitter changes the train split's shapes (labels and queries kept) and nothing else."""
    plain = generate("tiny", 3, tmp_path / "plain", workers=1, progress=False, compositions=12)
    jit = generate("tiny", 3, tmp_path / "jit", workers=1, progress=False, compositions=12, shape_jitter=0.2)
    assert jit["settings"]["shape_jitter"] == 0.2 and plain["settings"]["shape_jitter"] == 0.0
    assert read_jsonl(tmp_path / "plain" / "queries.jsonl") == read_jsonl(tmp_path / "jit" / "queries.jsonl")
    moved = _moved_by_split(tmp_path / "plain", tmp_path / "jit")
    assert all(moved["train"]) and not any(any(v) for s, v in moved.items() if s != "train")
    with pytest.raises(ValueError, match="shape jitter"):
        generate("tiny", 3, tmp_path / "bad", workers=1, progress=False, compositions=2, shape_jitter=0.7)


def test_subdivide_splits_long_edges_without_moving_the_surface():
    """subdivide: every edge at most max_edge, same area and bounds, each interior edge shared by two faces."""
    from compass_perception.benchmark.meshes.primitives import box, subdivide

    m = box(0.2, 0.01, 0.004)
    s = subdivide(m, 0.02)
    e = np.concatenate([s.f[:, [0, 1]], s.f[:, [1, 2]], s.f[:, [2, 0]]])
    assert np.linalg.norm(s.v[e[:, 0]] - s.v[e[:, 1]], axis=1).max() <= 0.02 + 1e-12
    assert np.isclose(s.areas().sum(), m.areas().sum())
    assert np.allclose(s.v.min(0), m.v.min(0)) and np.allclose(s.v.max(0), m.v.max(0))
    _, counts = np.unique(np.sort(e, axis=1), axis=0, return_counts=True)
    assert (counts == 2).all()  # closed and conforming: no T-junction, no crack


def test_bend_flat_bows_and_thickens_thin_objects_only():
    """bend_flat raises a fork's ends and thickens it, keeps it on the table, and leaves a mug alone."""
    from compass_perception.benchmark.generate import THICK_HEIGHT, bend_flat
    from compass_perception.benchmark.meshes import build_object

    rng = np.random.default_rng(0)
    fork = list(build_object("fork", rng).values())
    before = np.concatenate([m.v for m in fork])
    after = np.concatenate([m.v for m in bend_flat(fork, 0.1, np.random.default_rng(1))])
    h0, h1 = np.ptp(before[:, 2]), np.ptp(after[:, 2])
    assert h1 > 2 * h0 and abs(after[:, 2].min() - before[:, 2].min()) < 1e-9
    assert np.allclose(np.ptp(after[:, :2], 0), np.ptp(before[:, :2], 0))  # same footprint
    assert h1 <= THICK_HEIGHT + 0.1 * np.ptp(before[:, 0])
    mug = list(build_object("mug", rng).values())
    assert bend_flat(mug, 0.1, np.random.default_rng(1)) is mug
    assert bend_flat(fork, 0.0, np.random.default_rng(1)) is fork


def test_flat_bend_changes_train_split_only(tmp_path):
    """--flat-bend changes some train-split shapes, no val/test shape, and is recorded in the manifest."""
    plain = generate("tiny", 5, tmp_path / "plain", workers=1, progress=False, compositions=16)
    bent = generate("tiny", 5, tmp_path / "bent", workers=1, progress=False, compositions=16, flat_bend=0.1)
    assert bent["settings"]["flat_bend"] == 0.1 and plain["settings"]["flat_bend"] == 0.0
    moved = _moved_by_split(tmp_path / "plain", tmp_path / "bent")
    assert any(moved["train"]) and not any(any(v) for s, v in moved.items() if s != "train")
    with pytest.raises(ValueError, match="flat bend"):
        generate("tiny", 5, tmp_path / "bad", workers=1, progress=False, compositions=2, flat_bend=0.5)
