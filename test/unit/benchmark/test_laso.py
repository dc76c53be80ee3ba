"""compass-dataset import-laso: a LASO release written here in the official format, converted, loaded, trained on."""

from __future__ import annotations

import csv
import json
import pickle
import sys
from collections import Counter
from pathlib import Path

import numpy as np
import pytest
import torch
from compass_perception.benchmark.cli import main as dataset_main
from compass_perception.benchmark.dataset import BenchmarkDir, CompassDataset
from compass_perception.benchmark.laso import LASO_AFFORDANCES, LASO_CLASSES, import_laso, mapping_table
from compass_perception.benchmark.vocabulary import AFFORDANCE_INDEX, CATEGORIES, CATEGORY_INDEX

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "model"))  # compassnet_helpers
from compassnet_helpers import make_tiny_bert, tiny_config  # noqa: E402

N = 2048
#: (split, shape_id, class, [affordances]): mug and chair classes the vocabulary has, display under another
#: name, bag outside it (with "lift", an affordance outside it too); test's (mug, pour) is never trained on.
SHAPES = [
    ("train", "1b121101806758e4f9aec59741c69cf7", "mug", ["grasp", "wrap_grasp"]),
    ("train", "c623808300139bc3beedb4c8fd29e2d1", "mug", ["contain"]),
    ("train", "62c3b6eea96337609ae676623bdd3284", "chair", ["sit", "support"]),
    ("train", "uf5f3cd73-7f38-456e-bcb3-0f44bdf4e6a1", "bag", ["lift", "grasp"]),
    ("train", "b569ba9d9d74e7d5184dd44a99578080", "display", ["display"]),
    ("val", "d090b33ac316a4b8bc7f58784fda27b5", "mug", ["contain", "grasp"]),
    ("test", "be28bf161b022a1c178bbb7623060b16", "mug", ["pour", "grasp"]),
    ("test", "4a50449de8e26e82eacb498394990f0d", "bag", ["lift"]),
]


def _cloud(rng: np.random.Generator) -> np.ndarray:
    """A y-up shape: tall along y (as 3D-AffordanceNet's clouds stand), float32 like the release."""
    return (rng.normal(size=(N, 3)) * [0.2, 0.6, 0.2] + [0.1, 0.3, -0.2]).astype(np.float32)


def _question(c: str, a: str, k: int) -> str:
    return f"Q{k}: where on the {c} would you {a.replace('_', ' ')}?"


def write_release(folder: Path, shapes=SHAPES, csv_rows=None) -> dict:
    """anno_{split}.pkl, objects_{split}.pkl and Affordance-Question.csv as the official loader reads them."""
    rng = np.random.default_rng(0)
    folder.mkdir(parents=True, exist_ok=True)
    anno, objects = {}, {}
    for split, sid, cls, affs in shapes:
        pts = _cloud(rng)
        objects.setdefault(split, {})[sid] = pts
        for a in affs:
            mask = np.clip(rng.random(N) * 2 - 1, 0, 1).astype(np.float32)  # soft, about half zero
            anno.setdefault(split, []).append({"shape_id": sid, "class": cls, "affordance": a, "mask": mask})
    for split in anno:
        (folder / f"anno_{split}.pkl").write_bytes(pickle.dumps(anno[split]))
        (folder / f"objects_{split}.pkl").write_bytes(pickle.dumps(objects[split]))
    pairs = sorted({(c, a) for _, _, c, affs in shapes for a in affs})
    rows = csv_rows if csv_rows is not None else [
        {"Object": c, "Affordance": a, **{f"Question{k}": _question(c, a, k) for k in range(15)}} for c, a in pairs]
    with open(folder / "Affordance-Question.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=["Object", "Affordance", *(f"Question{k}" for k in range(15))])
        w.writeheader()
        w.writerows(rows)
    return {"anno": anno, "objects": objects}


@pytest.fixture(scope="module")
def release(tmp_path_factory):
    folder = tmp_path_factory.mktemp("laso") / "LASO_dataset"
    return folder, write_release(folder)


@pytest.fixture(scope="module")
def seen(release, tmp_path_factory):
    out = tmp_path_factory.mktemp("bench") / "laso_seen"
    return out, import_laso(release[0], "seen", out, progress=False)


def test_mapping_table_names_only_what_the_vocabulary_has():
    """Every LASO class/affordance maps to a vocabulary name or to None (kept under its LASO name)."""
    table = mapping_table()
    assert set(table["categories"]) == set(LASO_CLASSES) and set(table["affordances"]) == set(LASO_AFFORDANCES)
    assert all(v is None or v in CATEGORIES for v in table["categories"].values())
    assert all(v is None or v in AFFORDANCE_INDEX for v in table["affordances"].values())
    assert table["categories"]["display"] == "monitor" and table["categories"]["mug"] == "mug"
    assert table["categories"]["bag"] is None
    assert table["affordances"]["wrap_grasp"] == "wrapgrasp" and table["affordances"]["lift"] is None


def test_import_writes_one_composition_per_shape_with_the_official_questions(release, seen):
    """Splits, counts, regions = the shape's masks, Question0 on val/test only, Question1..14 on train."""
    folder, data = release
    out, manifest = seen
    assert manifest["settings"]["splits"] == {"train": "train", "val": "val", "test": "test_seen"}
    b = BenchmarkDir(out)
    assert Counter(c["split"] for c in b.compositions.values()) == {"train": 5, "val": 1, "test_seen": 2}
    n_anno = {s: len(a) for s, a in data["anno"].items()}
    by_split = Counter(q["split"] for q in b.queries)
    assert by_split == {"train": 14 * n_anno["train"], "val": n_anno["val"], "test_seen": n_anno["test"]}
    assert {q["template"] for q in b.queries if q["split"] == "train"} == {f"Question{k}" for k in range(1, 15)}
    assert {q["template"] for q in b.queries if q["split"] != "train"} == {"Question0"}
    assert all(q["kind"] == "positive" and q["target_instance"] == 0 for q in b.queries)
    q = next(q for q in b.queries if q["split"] == "test_seen" and q["laso_affordance"] == "pour")
    assert q["text"] == _question("mug", "pour", 0)
    masks = {(e["shape_id"], e["affordance"]): e["mask"] for s in data["anno"].values() for e in s}
    for cid, comp in b.compositions.items():
        arr = b.arrays(cid)
        sid = comp["shape_id"]
        assert arr["points"].shape == (N, 3) and arr["gt"].shape == (len(comp["regions"]), N)
        for r, reg in enumerate(comp["regions"]):
            np.testing.assert_allclose(arr["gt"][r], masks[(sid, reg["laso_affordance"])], atol=1e-3)
        np.testing.assert_array_equal(arr["pv_points"], arr["points"])
        src = data["objects"][comp["laso_split"]][sid].astype(np.float64)
        # y up -> z up, centred in x/y, resting on z = 0: the tall axis is z now
        p = arr["points"].astype(np.float64)
        assert abs(p[:, 2].min()) < 1e-6 and np.abs(p[:, :2].mean(0)).max() < 1e-2
        np.testing.assert_allclose(p[:, 2].std(), src[:, 1].std(), rtol=1e-2)
        np.testing.assert_allclose(p[:, 1].std(), src[:, 2].std(), rtol=1e-2)
        aff = arr["region_affordance"]
        assert [AFFORDANCE_INDEX.get(r["affordance"], -1) for r in comp["regions"]] == aff.tolist()
    counts = manifest["counts"]
    assert counts["categories_outside_vocabulary"] == ["bag"] and counts["affordances_outside_vocabulary"] == ["lift"]
    assert counts["test_combinations_not_in_train"] == [["mug", "pour"]]
    assert set(manifest["settings"]["files_sha256"]) == {
        "Affordance-Question.csv", *(f"{k}_{s}.pkl" for k in ("anno", "objects") for s in ("train", "val", "test"))}


def test_dataset_samples_carry_category_labels_and_minus_one_outside_the_vocabulary(seen):
    """CompassDataset reads it unchanged: one instance, soft GT, monitor for LASO display, -1 for bag."""
    out, _ = seen
    ds = CompassDataset(out, "train", points_per_object=None)
    labels = {}
    for i in range(len(ds)):
        s = ds[i]
        q = ds.queries[i]
        assert s["points"].shape == (N, 3) and set(np.unique(s["instance"])) == {0}
        assert 0 <= s["affordance"].min() and s["affordance"].max() <= 1 and s["affordance"].sum() > 0
        labels[q["laso_class"]] = (int(s["instance_category"][0]), s["intent_category"])
    assert labels == {"mug": (CATEGORY_INDEX["mug"],) * 2, "chair": (CATEGORY_INDEX["chair"],) * 2,
                      "display": (CATEGORY_INDEX["monitor"],) * 2, "bag": (-1, -1)}
    full, part = CompassDataset(out, "test_seen", 256), CompassDataset(out, "test_seen", 256, view="partial")
    np.testing.assert_array_equal(full[0]["points"], part[0]["points"])


def test_unseen_setting_fills_test_unseen_and_warns_on_a_folder_that_looks_seen(release, tmp_path, capsys):
    """--setting unseen: test -> test_unseen; the CLI warns when the test combinations do not fit the setting."""
    folder, _ = release
    assert dataset_main(["import-laso", "--laso", str(folder), "--setting", "unseen", "--out",
                         str(tmp_path / "u"), "--no-progress"]) == 0
    captured = capsys.readouterr()
    assert "warning" not in captured.err and "categories ['bag']" in captured.out
    assert {q["split"] for q in BenchmarkDir(tmp_path / "u").queries} == {"train", "val", "test_unseen"}
    assert dataset_main(["stats", str(tmp_path / "u"), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["splits"]["test_unseen"]["queries"] == 3
    assert dataset_main(["import-laso", "--laso", str(folder), "--setting", "seen", "--out",
                         str(tmp_path / "s"), "--no-progress"]) == 0
    assert "is this the unseen setting's folder?" in capsys.readouterr().err
    no_new = [s for s in SHAPES if s[3] != ["pour", "grasp"]]
    write_release(tmp_path / "seen_like", no_new)
    assert dataset_main(["import-laso", "--laso", str(tmp_path / "seen_like"), "--setting", "unseen", "--out",
                         str(tmp_path / "u2"), "--no-progress"]) == 0
    assert "is this the seen setting's folder?" in capsys.readouterr().err


def test_bad_releases_are_refused_with_a_message(tmp_path, capsys):
    """Missing questions, a mask of the wrong length, an unsafe pickle, half a split: exit 2 and say why."""
    def run(folder: Path) -> str:
        assert dataset_main(["import-laso", "--laso", str(folder), "--setting", "seen", "--out",
                             str(tmp_path / "out"), "--no-progress"]) == 2
        return capsys.readouterr().err

    a = tmp_path / "no_question"
    write_release(a, csv_rows=[{"Object": "mug", "Affordance": "grasp",
                                **{f"Question{k}": "x" for k in range(15)}}])
    assert "no training question (Question1, ...) for class 'bag', affordance 'grasp'" in run(a)
    b = tmp_path / "short_mask"
    write_release(b)
    anno = pickle.loads((b / "anno_val.pkl").read_bytes())
    anno[0]["mask"] = anno[0]["mask"][:100]
    (b / "anno_val.pkl").write_bytes(pickle.dumps(anno))
    assert "mask must hold 2048 values" in run(b)
    c = tmp_path / "unsafe"
    write_release(c)
    (c / "objects_test.pkl").write_bytes(pickle.dumps(Counter(a=1)))
    assert "refusing to build collections.Counter" in run(c)
    d = tmp_path / "half"
    write_release(d)
    (d / "objects_val.pkl").unlink()
    assert "not objects_val.pkl" in run(d)
    assert "not found" in run(tmp_path / "nowhere")
    assert not (tmp_path / "out").exists() and not (tmp_path / ".out.partial").exists()


def test_compass_train_and_eval_run_on_the_imported_release(seen, tmp_path, capsys):
    """A 2-step compass-train (multi-query batches, category losses with -1 labels) then compass-eval."""
    from compass_perception.model.configuration_compassnet import save_config
    from compass_perception.training import evaluate
    from compass_perception.training import train as train_cli

    out, _ = seen
    torch.set_num_threads(1)
    text = make_tiny_bert(tmp_path / "tiny_bert")
    cfg = tiny_config(text, train={"queries_per_composition": 2, "batch_size": 2, "intent_warm_start_steps": 5},
                      head={"intent_match": True, "match_categories": True}, loss={"lambda_cat": 0.5})
    save_config(cfg, tmp_path / "cfg.yaml")
    run = tmp_path / "run"
    assert train_cli.main(["--config", str(tmp_path / "cfg.yaml"), "--data", str(out), "--out", str(run),
                           "--max-steps", "2", "--no-progress"]) == 0
    rows = [json.loads(x) for x in (run / "metrics.jsonl").read_text().splitlines()]
    train_rows = [r for r in rows if r["kind"] == "train"]
    assert [r["step"] for r in train_rows] == [1, 2] and all(np.isfinite(r["loss"]) for r in train_rows)
    assert "cat" in train_rows[0]
    capsys.readouterr()
    assert evaluate.main(["--checkpoint", str(run / "final"), "--data", str(out), "--split", "test_seen",
                          "--points", "256", "--no-progress", "--json"]) == 0
    res = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert res["n_positive"] == 3 and res["n_negative"] == 0 and 0 <= res["aiou"] <= 1
    assert set(res["per_affordance"]) == {"grasp", "pour", "lift"}


@pytest.mark.parametrize("protocol", [2, 4, 5])
def test_release_pickles_of_numpy_1_and_2_load(tmp_path, protocol):
    """Arrays pickled under numpy 2.x (numpy._core.*) at any protocol, or 1.x (numpy.core.*), load as written.

    (The numpy 1.x names are written into a protocol-2 pickle, whose globals are plain text lines.)
    """
    from compass_perception.benchmark.laso import load_pickle

    value = {"1b12": np.arange(6, dtype=np.float32).reshape(2, 3), "c623": np.float32(0.5)}
    data = pickle.dumps(value, protocol=protocol)
    assert b"numpy._core" in data
    for blob in (data, data.replace(b"numpy._core", b"numpy.core")) if protocol == 2 else (data,):
        (tmp_path / "objects_test.pkl").write_bytes(blob)
        got = load_pickle(tmp_path / "objects_test.pkl")
        np.testing.assert_array_equal(got["1b12"], value["1b12"])
        assert got["c623"] == value["c623"]
