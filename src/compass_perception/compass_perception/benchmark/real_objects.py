"""Real meshes as benchmark instances: the annotation file, part rules, and a loaded library.

A folder of real meshes (OBJ / PLY, URDF folders included: their mesh files are named in the
annotation) plus an annotation file (`real_objects.json` beside this module, or any file of the same
form) give instances with the same contract as the procedural builders: a dict part name -> Mesh, in
the category's part order, resting on z = 0 and centred in xy, in metres. The procedural benchmark code
(generate.py) then samples, renders and labels them exactly as it does procedural objects.

Annotation, one entry per object: `id`, `path` (relative to the mesh folder), `category` (a vocabulary
category), `split` ("train": training, validation and calibration may use it; "heldout": evaluation
only), `group` (identical shapes in other colours share one group, and one split), `scale` (file units
to metres), `pose` ("upright": the file's z axis is up; "flat": principal axes, longest -> x, shortest ->
z, the way a tool lies on a table) and `rule`, which assigns every triangle to one part:
  whole   {"part": P}: every triangle.
  axis    {"from": "thick"|"thin"|"wide"|"narrow", "parts": [[P, f], ...]}: along x from the end whose
          last 15% is thicker (z extent) / thinner / wider (y extent) / narrower; a triangle belongs to
          the first part whose cumulative fraction f its centroid does not exceed.
  height  {"parts": [[P, f], ...]}: the same along z from the bottom.
  radial  {"inner": P, "outer": Q, "fraction": f}: Q where the centroid's xy distance from the centre
          exceeds f times the largest, else P (a plate's rim).
  handle  {"body": P, "handle": Q, ["spout": S]}: the body is the solid of revolution around the axis of
          the lowest 15% of the object; triangles further out than 1.12 x its radius are the handle, and
          with a spout those of them in the top 25% on the side away from the handle are the spout.
Every part of the category must receive triangles; a rule that leaves one empty is an error.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from compass_perception.benchmark.meshes import Mesh
from compass_perception.benchmark.vocabulary import CATEGORIES

#: The project's annotation of the real meshes it was built with (household objects, workshop tools).
DEFAULT_ANNOTATIONS = Path(__file__).with_name("real_objects.json")
REAL_SPLITS = ("train", "heldout")
_MAX_TRIANGLES = 20000
_END = 0.15


@dataclass(frozen=True)
class RealObject:
    """One annotated real mesh (see the module docstring for the fields)."""

    id: str
    path: str
    category: str
    split: str
    group: str
    scale: float
    pose: str
    rule: dict


def load_annotations(path: str | Path = DEFAULT_ANNOTATIONS) -> list[RealObject]:
    """Read and validate an annotation file."""
    doc = json.loads(Path(path).read_text())
    out, groups = [], {}
    for e in doc["objects"]:
        obj = RealObject(e["id"], e["path"], e["category"], e["split"], e.get("group", e["id"]),
                         float(e.get("scale", 1.0)), e.get("pose", "upright"), e["rule"])
        if obj.category not in CATEGORIES:
            raise ValueError(f"{path}: object {obj.id!r} has unknown category {obj.category!r}")
        if obj.split not in REAL_SPLITS:
            raise ValueError(f"{path}: object {obj.id!r} has split {obj.split!r}; use one of {REAL_SPLITS}")
        if obj.pose not in ("upright", "flat"):
            raise ValueError(f"{path}: object {obj.id!r} has pose {obj.pose!r}; use upright or flat")
        if groups.setdefault(obj.group, obj.split) != obj.split:
            raise ValueError(f"{path}: shape group {obj.group!r} is in both splits; a group must be in one")
        out.append(obj)
    if len({o.id for o in out}) != len(out):
        raise ValueError(f"{path}: object ids are not unique")
    return out


def _read_mesh(file: Path, scale: float) -> Mesh:
    import open3d as o3d

    if not file.is_file():
        raise FileNotFoundError(f"real mesh {file} does not exist")
    m = o3d.io.read_triangle_mesh(str(file), enable_post_processing=False, print_progress=False)
    if len(m.triangles) == 0:
        raise ValueError(f"{file} holds no triangles")
    m.remove_duplicated_vertices()
    m.remove_degenerate_triangles()
    if len(m.triangles) > _MAX_TRIANGLES:
        m = m.simplify_quadric_decimation(_MAX_TRIANGLES)
    return Mesh(np.asarray(m.vertices, np.float64) * scale, np.asarray(m.triangles, np.int32))


def _rest(mesh: Mesh, pose: str) -> Mesh:
    """The mesh in its resting frame: (flat) principal axes, then on z = 0, centred in xy."""
    v = mesh.v
    if pose == "flat":
        c = v.mean(0)
        _, vecs = np.linalg.eigh(np.cov((v - c).T))
        rot = vecs[:, ::-1].T  # rows: longest, middle, shortest axis
        if np.linalg.det(rot) < 0:
            rot[2] *= -1
        v = (v - c) @ rot.T
    lo, hi = v.min(0), v.max(0)
    return Mesh(v - np.array([(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, lo[2]]), mesh.f)


def _cumulative(t: np.ndarray, parts: list) -> np.ndarray:
    """Part index of each normalised coordinate t in [0, 1] for [[name, cumulative fraction], ...]."""
    edges = np.array([f for _, f in parts], np.float64)
    return np.minimum(np.searchsorted(edges, t, side="left"), len(parts) - 1)


def _assign(mesh: Mesh, rule: dict) -> dict[str, np.ndarray]:
    """Triangle mask of every part the rule names."""
    v, f = mesh.v, mesh.f
    cen = v[f].mean(1)
    kind = rule["kind"]
    if kind == "whole":
        return {rule["part"]: np.ones(len(f), bool)}
    if kind in ("axis", "height"):
        axis = 0 if kind == "axis" else 2
        lo, hi = v[:, axis].min(), v[:, axis].max()
        t = (cen[:, axis] - lo) / max(hi - lo, 1e-9)
        if kind == "axis":
            measure = 2 if rule["from"] in ("thick", "thin") else 1
            tv = (v[:, 0] - lo) / max(hi - lo, 1e-9)

            def extent(sel: np.ndarray) -> float:
                return float(np.ptp(v[sel, measure])) if sel.any() else 0.0

            low_end, high_end = extent(tv <= _END), extent(tv >= 1 - _END)
            want_big = rule["from"] in ("thick", "wide")
            if (high_end > low_end) == want_big:
                t = 1 - t
        idx = _cumulative(t, rule["parts"])
        return {name: idx == i for i, (name, _) in enumerate(rule["parts"])}
    if kind == "radial":
        r = np.hypot(cen[:, 0], cen[:, 1])
        outer = r > rule["fraction"] * r.max()
        return {rule["inner"]: ~outer, rule["outer"]: outer}
    if kind == "handle":
        h = v[:, 2].max()
        base = v[v[:, 2] <= 0.15 * h]
        centre = (base[:, :2].min(0) + base[:, :2].max(0)) / 2
        radius = float(np.percentile(np.hypot(*(base[:, :2] - centre).T), 98))
        d = cen[:, :2] - centre
        out = np.hypot(d[:, 0], d[:, 1]) > 1.12 * radius
        masks = {rule["body"]: ~out, rule["handle"]: out.copy()}
        if "spout" in rule and out.any():
            side = d[out].mean(0)
            side /= max(np.linalg.norm(side), 1e-9)
            spout = out & (d @ side < 0) & (cen[:, 2] > 0.75 * h)
            masks[rule["handle"]] = out & ~spout
            masks[rule["spout"]] = spout
        return masks
    raise ValueError(f"unknown part rule {kind!r}")


def build_real(obj: RealObject, root: str | Path) -> dict[str, Mesh]:
    """Parts (category part order) of a real object, resting on z = 0 and centred in xy."""
    mesh = _rest(_read_mesh(Path(root) / obj.path, obj.scale), obj.pose)
    masks = _assign(mesh, obj.rule)
    parts = {}
    for name in CATEGORIES[obj.category].parts:
        sel = masks.get(name)
        if sel is None or not sel.any():
            raise ValueError(f"real object {obj.id!r}: its rule gives part {name!r} of "
                             f"{obj.category!r} no triangles")
        parts[name] = Mesh(mesh.v, mesh.f[sel])
    extra = set(masks) - set(parts)
    if extra:
        raise ValueError(f"real object {obj.id!r}: rule names parts {sorted(extra)} that {obj.category!r} lacks")
    return parts


class RealLibrary:
    """The real objects of one split, by category; meshes are built on first use and cached."""

    def __init__(self, root: str | Path, split: str, annotations: str | Path = DEFAULT_ANNOTATIONS):
        if split not in REAL_SPLITS:
            raise ValueError(f"unknown real split {split!r}; choose one of {REAL_SPLITS}")
        self.root = Path(root)
        if not self.root.is_dir():
            raise FileNotFoundError(f"real mesh folder {self.root} does not exist")
        self.split = split
        self.annotations = str(annotations)
        objects = [o for o in load_annotations(annotations) if o.split == split]
        missing = [o.path for o in objects if not (self.root / o.path).is_file()]
        if missing:
            raise FileNotFoundError(f"{len(missing)} annotated meshes are missing under {self.root}, "
                                    f"e.g. {missing[0]}")
        self.by_category: dict[str, list[RealObject]] = {}
        for o in objects:
            self.by_category.setdefault(o.category, []).append(o)

    @property
    def categories(self) -> set[str]:
        """Categories with at least one real object in this split."""
        return set(self.by_category)

    def draw(self, category: str, rng: np.random.Generator) -> tuple[str, dict[str, Mesh]]:
        """(object id, parts) of a random real object of `category` (must be in `categories`)."""
        objs = self.by_category[category]
        obj = objs[int(rng.integers(len(objs)))]
        key = (str(self.root), obj.id)
        if key not in _PARTS:
            _PARTS[key] = build_real(obj, self.root)
        return obj.id, _PARTS[key]


_PARTS: dict[tuple[str, str], dict[str, Mesh]] = {}  # per process: forked generation workers share it
