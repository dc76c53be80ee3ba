"""Real meshes in the benchmark: the annotation file, the part rules, real-only and mixed generation."""

import json
import os
from pathlib import Path

import numpy as np
import open3d as o3d
import pytest
from compass_perception.benchmark.dataset import CompassDataset
from compass_perception.benchmark.generate import RealConfig, generate
from compass_perception.benchmark.meshes import Mesh, box
from compass_perception.benchmark.real_objects import (
    DEFAULT_ANNOTATIONS,
    RealLibrary,
    build_real,
    load_annotations,
)
from compass_perception.benchmark.vocabulary import CATEGORIES

# The real meshes live outside the repository (a user's clone has none): COMPASS_REAL_MESHES or ../shared/data.
SHARED = Path(os.environ.get("COMPASS_REAL_MESHES", Path(__file__).resolve().parents[3].parent / "shared" / "data"))
needs_shared = pytest.mark.skipif(not (SHARED / "household").is_dir(),
                                  reason=f"real meshes not present at {SHARED} (the project's CI has them)")


def _rule_parts(rule: dict) -> set[str]:
    if rule["kind"] == "whole":
        return {rule["part"]}
    if rule["kind"] in ("axis", "height"):
        return {p for p, _ in rule["parts"]}
    if rule["kind"] == "radial":
        return {rule["inner"], rule["outer"]}
    return {rule[k] for k in ("body", "handle", "spout") if k in rule}


def test_project_annotation_is_consistent():
    objs = load_annotations()
    held = [o for o in objs if o.split == "heldout"]
    assert len(held) >= 30, "at least 30 held-out real objects"
    groups = {}
    for o in objs:
        assert groups.setdefault(o.group, o.split) == o.split
        assert _rule_parts(o.rule) == set(CATEGORIES[o.category].parts), o.id
        assert not Path(o.path).is_absolute() and ".." not in Path(o.path).parts


def test_annotation_errors(tmp_path):
    bad = {"objects": [{"id": "a", "path": "a.obj", "category": "violin", "split": "train",
                        "rule": {"kind": "whole", "part": "body"}}]}
    f = tmp_path / "a.json"
    f.write_text(json.dumps(bad))
    with pytest.raises(ValueError, match="unknown category"):
        load_annotations(f)
    bad["objects"] = [
        {"id": "a", "path": "a.obj", "category": "cup", "split": "train", "group": "g",
         "rule": {"kind": "whole", "part": "body"}},
        {"id": "b", "path": "b.obj", "category": "cup", "split": "heldout", "group": "g",
         "rule": {"kind": "whole", "part": "body"}},
    ]
    f.write_text(json.dumps(bad))
    with pytest.raises(ValueError, match="both splits"):
        load_annotations(f)


def _write(mesh: Mesh, path: Path, scale: float = 1.0) -> None:
    m = o3d.geometry.TriangleMesh(o3d.utility.Vector3dVector(mesh.v / scale), o3d.utility.Vector3iVector(mesh.f))
    path.parent.mkdir(parents=True, exist_ok=True)
    assert o3d.io.write_triangle_mesh(str(path), m)


def test_axis_rule_finds_the_thick_end_in_any_orientation(tmp_path):
    """A knife-like bar: thick handle, thin blade; stored standing in millimetres, laid flat by pose."""
    handle = box(0.08, 0.02, 0.02, c=(-0.06, 0, 0))
    blade = box(0.12, 0.03, 0.003, c=(0.04, 0, 0))
    knife = Mesh.concat([handle, blade])
    rot = np.array([[0.0, 0, 1], [0, 1, 0], [-1, 0, 0]])  # long axis along z in the file
    _write(knife.transformed(rot), tmp_path / "m" / "knife.ply", scale=0.001)
    ann = {"objects": [{"id": "k", "path": "knife.ply", "category": "knife", "split": "heldout", "scale": 0.001,
                        "pose": "flat", "rule": {"kind": "axis", "from": "thick",
                                                 "parts": [["handle", 0.4], ["blade", 0.9], ["point", 1.0]]}}]}
    (tmp_path / "ann.json").write_text(json.dumps(ann))
    parts = build_real(load_annotations(tmp_path / "ann.json")[0], tmp_path / "m")
    assert list(parts) == list(CATEGORIES["knife"].parts)
    allv = np.concatenate([m.v[np.unique(m.f)] for m in parts.values()])
    assert allv[:, 2].min() == pytest.approx(0.0, abs=1e-9)
    assert np.ptp(allv[:, 0]) == pytest.approx(0.2, abs=2e-3)  # metres, longest axis on x
    assert np.ptp(allv[:, 2]) < 0.025  # lying flat
    h = parts["handle"].v[parts["handle"].f].mean(1)
    b = parts["blade"].v[parts["blade"].f].mean(1)
    p = parts["point"].v[parts["point"].f].mean(1)
    # the handle is the thick end and the point the far end of the blade, whichever way PCA turned it
    assert np.sign(h[:, 0].mean()) != np.sign(p[:, 0].mean())
    assert abs(p[:, 0].mean()) > abs(b[:, 0].mean())
    assert np.ptp(h[:, 2]) > 0.015


def test_rule_leaving_a_part_empty_is_an_error(tmp_path):
    _write(box(0.1, 0.1, 0.1, c=(0, 0, 0.05)), tmp_path / "m" / "b.obj")
    ann = {"objects": [{"id": "b", "path": "b.obj", "category": "mug", "split": "train",
                        "rule": {"kind": "whole", "part": "body"}}]}
    (tmp_path / "ann.json").write_text(json.dumps(ann))
    with pytest.raises(ValueError, match="no triangles"):
        build_real(load_annotations(tmp_path / "ann.json")[0], tmp_path / "m")
    (tmp_path / "empty").mkdir()
    with pytest.raises(FileNotFoundError, match="missing"):
        RealLibrary(tmp_path / "empty", "train", tmp_path / "ann.json")


def test_a_split_without_a_share_gets_no_composition_whatever_the_count():
    from compass_perception.benchmark.generate import REAL_ONLY_FRACTIONS, make_plans

    for n in (1, 3, 7, 401):
        splits = {p.split for p in make_plans(n, 0, ["knife-scissors:cut"], REAL_ONLY_FRACTIONS)}
        assert splits <= {"test_seen", "test_unseen"}, (n, splits)


def test_generate_refuses_to_replace_a_folder_with_foreign_files(tmp_path, tiny_dir):
    import shutil

    out = tmp_path / "b"
    shutil.copytree(tiny_dir, out)
    (out / "notes.txt").write_text("mine")
    with pytest.raises(ValueError, match="did not write"):
        generate("tiny", 0, out, workers=1, progress=False, compositions=2)
    assert (out / "notes.txt").read_text() == "mine"


@needs_shared
def test_every_annotated_object_builds():
    for o in load_annotations(DEFAULT_ANNOTATIONS):
        parts = build_real(o, SHARED)
        allv = np.concatenate([m.v[np.unique(m.f)] for m in parts.values()])
        assert 0.03 < np.ptp(allv, 0).max() < 0.6, o.id  # metres
        assert all(len(m.f) for m in parts.values())


@needs_shared
def test_real_only_heldout_benchmark(tmp_path):
    out = tmp_path / "real"
    m = generate("tiny", 3, out, workers=1, progress=False, compositions=6,
                 real=RealConfig(str(SHARED), "heldout", only=True))
    held = {o.id for o in load_annotations() if o.split == "heldout"}
    comps = [json.loads(line) for line in open(out / "compositions.jsonl")]
    sources = [i["source"] for c in comps for i in c["instances"]]
    assert all(s.startswith("real:") and s[5:] in held for s in sources)
    assert m["name"] == "compass-real" and set(m["settings"]["real"]["objects"]) <= held
    assert {c["split"] for c in comps} <= {"test_seen", "test_unseen"}
    ds = CompassDataset(out, "test_unseen", points_per_object=256, view="partial")
    s = ds[0]
    assert s["points"].shape[1] == 3 and len(np.unique(s["instance"])) >= 2


@needs_shared
def test_mixed_benchmark_keeps_procedural_draws_apart_from_real_ones(tmp_path):
    mixed = generate("tiny", 4, tmp_path / "mixed", workers=1, progress=False, compositions=8,
                     real=RealConfig(str(SHARED), "train", fraction=1.0))
    comps = [json.loads(line) for line in open(tmp_path / "mixed" / "compositions.jsonl")]
    train_ids = {o.id for o in load_annotations() if o.split == "train"}
    lib = RealLibrary(SHARED, "train")
    for c in comps:
        for i in c["instances"]:
            if i["category"] in lib.categories:
                assert i["source"][5:] in train_ids  # fraction 1: every such instance is real
            else:
                assert i["source"] == "procedural"
    assert mixed["name"] == "compass-mixed"
