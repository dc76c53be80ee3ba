"""LASO release -> this benchmark's on-disk format (`compass-dataset import-laso`).

LASO (Li et al., "LASO: Language-guided Affordance Segmentation on 3D Object", CVPR 2024) pairs
3D-AffordanceNet point clouds with questions. Its release, as the official loader (yl3800/LASO,
data_utils/shapenetpart.py) reads it, is one folder per setting holding
  anno_{train,val,test}.pkl     a list of {"shape_id": str, "class": str (lower case, e.g. "door"),
                                "affordance": str (e.g. "open", "wrap_grasp"), "mask": (2048,) float32 in [0,1]}
  objects_{train,val,test}.pkl  a dict str(shape_id) -> (2048, 3) point cloud
  Affordance-Question.csv       one row per (class, affordance): columns Object, Affordance, Question0..Question14
The official loader pairs a training sample with a random one of Question1..Question14 at every draw and
every validation and test sample with Question0, so no evaluation question is ever trained on.

The conversion (one LASO sample = one query on a one-object composition):
- one composition per (split, shape): instance 0 is the shape; its regions are the split's annotations of
  that shape (one region per annotation, its mask as the soft ground truth);
- queries: train gets one query per (annotation, training question), so an epoch of compass-train visits
  each annotation once per question (Question1..14: 14 times); val and test get Question0 only. Every
  query is a positive (LASO has no query that nothing satisfies: abstention is not measured on it);
- splits: train -> train, val -> val, test -> test_seen (--setting seen) or test_unseen (--setting unseen);
- vocabulary: LASO names are mapped to vocabulary.py's where the vocabulary has the same thing under
  another name (CATEGORY_RENAMES, AFFORDANCE_RENAMES); names the vocabulary lacks are kept as LASO spells
  them. Such a category has index -1 in instance_category / intent_category (the category losses skip
  it); such an affordance has region_affordance -1 and is reported under its LASO name by compass-eval;
- geometry: the release's y-up clouds are turned z-up (--up-axis y, the ShapeNet/PartNet convention
  3D-AffordanceNet inherits; --up-axis z keeps the axes), centred in x, y and lowered onto z = 0. The
  scale is the release's (normalised shapes, not metres); CompassNet normalises every object itself;
- views: LASO has full clouds only. The pv_* arrays are copies of the full cloud (no camera arrays), so
  `--view partial` loads the same points as `--view full`.
The release pickles are read with an unpickler that builds only numpy arrays and plain containers, so a
tampered file cannot run code.
"""

from __future__ import annotations

import csv
import hashlib
import json
import pickle
import shutil
import time
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from compass_perception.benchmark.generate import FORMAT_VERSION, _check_output, publish, split_stats
from compass_perception.benchmark.vocabulary import AFFORDANCE_INDEX, CATEGORIES, CATEGORY_INDEX

LASO_SPLITS = ("train", "val", "test")
SETTINGS = ("seen", "unseen")
UP_AXES = ("y", "z")
QUESTION_FILE = "Affordance-Question.csv"
#: The question every validation and test sample gets; training draws from the others (Question1..).
EVAL_QUESTION = 0
#: The official loader's class and affordance lists (their order is its label order; 17 affordances occur).
LASO_CLASSES = ("bag", "bed", "bowl", "clock", "dishwasher", "display", "door", "earphone", "faucet", "hat",
                "storagefurniture", "keyboard", "knife", "laptop", "microwave", "mug", "refrigerator", "chair",
                "scissors", "table", "trashcan", "vase", "bottle")
LASO_AFFORDANCES = ("lay", "sit", "support", "grasp", "lift", "contain", "open", "wrap_grasp", "pour", "move",
                    "display", "push", "pull", "listen", "wear", "press", "cut", "stab")
#: LASO class -> vocabulary category where the vocabulary names the same object otherwise.
CATEGORY_RENAMES = {"display": "monitor", "earphone": "headphones"}
#: LASO affordance -> vocabulary affordance where only the spelling differs.
AFFORDANCE_RENAMES = {"wrap_grasp": "wrapgrasp"}
SHARD_SIZE = 256
#: What a release pickle may build: numpy arrays, dtypes and scalars (numpy 1.x and 2.x module names).
_PICKLE_GLOBALS = frozenset({
    ("numpy", "ndarray"), ("numpy", "dtype"), ("_codecs", "encode"), ("collections", "OrderedDict"),
    *((m, n) for m in ("numpy.core.multiarray", "numpy._core.multiarray") for n in ("_reconstruct", "scalar")),
    ("numpy.core.numeric", "_frombuffer"), ("numpy._core.numeric", "_frombuffer"),
})


def compass_category(laso_class: str) -> str:
    """The category name a LASO class gets (the vocabulary's where it has the object, else LASO's own)."""
    return CATEGORY_RENAMES.get(laso_class, laso_class)


def compass_affordance(laso_affordance: str) -> str:
    """The affordance name a LASO affordance gets (the vocabulary's spelling where it has it)."""
    return AFFORDANCE_RENAMES.get(laso_affordance, laso_affordance)


def mapping_table() -> dict[str, dict[str, str | None]]:
    """Every LASO class and affordance -> its vocabulary name, or None where the vocabulary lacks it."""
    return {
        "categories": {c: compass_category(c) if compass_category(c) in CATEGORIES else None for c in LASO_CLASSES},
        "affordances": {a: compass_affordance(a) if compass_affordance(a) in AFFORDANCE_INDEX else None
                        for a in LASO_AFFORDANCES},
    }


class _ArrayUnpickler(pickle.Unpickler):
    def find_class(self, module: str, name: str) -> Any:
        if (module, name) not in _PICKLE_GLOBALS:
            raise pickle.UnpicklingError(f"refusing to build {module}.{name} (a LASO pickle holds only numpy "
                                         "arrays, lists and dicts)")
        return super().find_class(module, name)


def load_pickle(path: Path) -> Any:
    """A release pickle's content, built by an unpickler that allows numpy arrays and containers only."""
    try:
        with open(path, "rb") as f:
            return _ArrayUnpickler(f).load()
    except (pickle.UnpicklingError, EOFError, AttributeError, ImportError, IndexError, TypeError) as e:
        raise ValueError(f"{path}: not a LASO pickle ({e})") from e


def read_questions(path: Path) -> dict[tuple[str, str], dict[int, str]]:
    """Affordance-Question.csv as {(class, affordance): {question number: text}} (empty cells left out)."""
    with open(path, newline="", encoding="utf-8-sig") as f:
        reader = csv.DictReader(f)
        cols = reader.fieldnames or []
        if "Object" not in cols or "Affordance" not in cols:
            raise ValueError(f"{path}: needs the columns Object and Affordance, has {cols}")
        numbered = {int(c[len("Question"):]): c for c in cols if c.startswith("Question") and c[8:].isdigit()}
        if EVAL_QUESTION not in numbered or len(numbered) < 2:
            raise ValueError(f"{path}: needs Question{EVAL_QUESTION} and at least one training question "
                             f"(Question1, ...), has {sorted(numbered.values())}")
        out: dict[tuple[str, str], dict[int, str]] = {}
        for row in reader:
            key = (row["Object"].strip().lower(), row["Affordance"].strip())
            if key in out:
                raise ValueError(f"{path}: two rows for {key}")
            out[key] = {k: row[c].strip() for k, c in numbered.items() if (row.get(c) or "").strip()}
    return out


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def release_splits(root: Path) -> list[str]:
    """The LASO splits whose two pickles are in `root` (a split with one of the two is an error)."""
    if not root.is_dir():
        raise FileNotFoundError(f"LASO folder {root} not found")
    found = []
    for s in LASO_SPLITS:
        have = [(root / f"{kind}_{s}.pkl").is_file() for kind in ("anno", "objects")]
        if all(have):
            found.append(s)
        elif any(have):
            missing = "objects" if have[0] else "anno"
            raise ValueError(f"{root} has one of split {s}'s pickles but not {missing}_{s}.pkl")
    if not found:
        raise ValueError(f"{root} holds no LASO split (anno_train.pkl + objects_train.pkl, _val, _test)")
    if not (root / QUESTION_FILE).is_file():
        raise FileNotFoundError(f"{root} has no {QUESTION_FILE}")
    return found


def to_table_frame(points: np.ndarray, up_axis: str) -> tuple[np.ndarray, np.ndarray]:
    """(points z up, centred in x/y, lowest point at z = 0; (4,4) release-to-table transform)."""
    if up_axis not in UP_AXES:
        raise ValueError(f"up axis must be one of {UP_AXES}, got {up_axis!r}")
    t = np.eye(4)
    if up_axis == "y":  # +90 degrees about x: y -> z, z -> -y
        t[:3, :3] = [[1, 0, 0], [0, 0, -1], [0, 1, 0]]
    p = points @ t[:3, :3].T
    shift = -np.array([*p[:, :2].mean(0), p[:, 2].min()])
    t[:3, 3] = shift
    return p + shift, t


def _check_sample(split: str, entry: Any, objects: dict) -> tuple[str, str, str, np.ndarray]:
    """(shape_id, class, affordance, mask) of one annotation, checked against its point cloud."""
    if not isinstance(entry, dict) or not {"shape_id", "class", "affordance", "mask"} <= set(entry):
        raise ValueError(f"anno_{split}.pkl: an entry is not a dict with shape_id, class, affordance, mask: "
                         f"{str(entry)[:120]}")
    sid, cls, aff = str(entry["shape_id"]), str(entry["class"]).lower(), str(entry["affordance"])
    if sid not in objects:
        raise ValueError(f"anno_{split}.pkl: shape {sid} is not in objects_{split}.pkl")
    mask = np.asarray(entry["mask"], np.float32).reshape(-1)
    n = len(objects[sid])
    if len(mask) != n or not np.isfinite(mask).all() or mask.min() < 0 or mask.max() > 1:
        raise ValueError(f"anno_{split}.pkl: shape {sid} ({cls}, {aff}): the mask must hold {n} values in "
                         f"[0, 1], has {len(mask)} in [{mask.min():.3g}, {mask.max():.3g}]")
    return sid, cls, aff, mask


def _cloud(split: str, sid: str, value: Any) -> np.ndarray:
    pts = np.asarray(value, np.float64)
    if pts.ndim != 2 or pts.shape[1] != 3 or len(pts) == 0 or not np.isfinite(pts).all():
        raise ValueError(f"objects_{split}.pkl: shape {sid} is not a finite (N, 3) cloud (shape {pts.shape})")
    return pts


def read_split(root: Path, split: str) -> tuple[dict[str, list[tuple[str, str, np.ndarray]]], dict[str, Any]]:
    """One split's annotations by shape id ([(class, affordance, mask)]) and its point clouds by shape id."""
    anno, objects = load_pickle(root / f"anno_{split}.pkl"), load_pickle(root / f"objects_{split}.pkl")
    if not isinstance(anno, list) or not isinstance(objects, dict):
        raise ValueError(f"{root}: anno_{split}.pkl must hold a list and objects_{split}.pkl a dict "
                         f"(hold {type(anno).__name__} and {type(objects).__name__})")
    objects = {str(k): v for k, v in objects.items()}
    by_shape: dict[str, list[tuple[str, str, np.ndarray]]] = defaultdict(list)
    for entry in anno:
        sid, cls, aff, mask = _check_sample(split, entry, objects)
        by_shape[sid].append((cls, aff, mask))
    return by_shape, objects


def _question_numbers(split: str, combos: set[tuple[str, str]],
                      questions: dict[tuple[str, str], dict[int, str]]) -> dict[tuple[str, str], list[int]]:
    """The question numbers each (class, affordance) of `split` gets: the training ones, or Question0."""
    out = {}
    for c, a in sorted(combos):
        have = questions.get((c, a), {})
        out[(c, a)] = ([k for k in sorted(have) if k != EVAL_QUESTION] if split == "train"
                       else [EVAL_QUESTION] if EVAL_QUESTION in have else [])
        if not out[(c, a)]:
            which = "training question (Question1, ...)" if split == "train" else f"Question{EVAL_QUESTION}"
            raise ValueError(f"{QUESTION_FILE} has no {which} for class {c!r}, affordance {a!r} "
                             f"(used in anno_{split}.pkl)")
    return out


def _shape_composition(cid: str, laso_split: str, split: str, partition: str, sid: str,
                       rows: list[tuple[str, str, np.ndarray]], cloud: tuple[np.ndarray, np.ndarray],
                       questions: dict[tuple[str, str], dict[int, str]],
                       numbers: dict[tuple[str, str], list[int]]) -> tuple[dict[str, np.ndarray], dict, list[dict]]:
    """(shard arrays, composition record, queries) of one shape: `rows` are its (class, affordance, mask)."""
    classes = {c for c, _, _ in rows}
    if len(classes) > 1:
        raise ValueError(f"anno_{laso_split}.pkl: shape {sid} is annotated as several classes {sorted(classes)}")
    cls = rows[0][0]
    category = compass_category(cls)
    regions, queries = [], []
    for r, (_, aff, _) in enumerate(rows):
        name = compass_affordance(aff)
        regions.append({"instance": 0, "affordance": name, "laso_affordance": aff, "parts": ["whole"], "sigma": None})
        queries += [{
            "composition": cid, "split": split, "text": questions[(cls, aff)][k], "affordance": name,
            "target_instance": 0, "kind": "positive", "region": r, "target_category": category,
            "target_parts": ["whole"], "pair": "", "source": "laso", "style": "laso_question",
            "partition": partition, "purpose": None, "purpose_category": None, "template": f"Question{k}",
            "laso_class": cls, "laso_affordance": aff, "shape_id": sid,
        } for k in numbers[(cls, aff)]]
    pts, pose = cloud
    n = len(pts)
    points = pts.astype(np.float16)
    instance, part = np.zeros(n, np.uint8), np.zeros(n, np.uint8)
    gt = np.stack([m for _, _, m in rows]).astype(np.float16)
    arrays = {
        "points": points, "instance": instance, "part": part, "gt": gt,
        "region_instance": np.zeros(len(rows), np.int16),
        "region_affordance": np.array([AFFORDANCE_INDEX.get(r["affordance"], -1) for r in regions], np.int16),
        "pv_points": points, "pv_instance": instance, "pv_part": part, "pv_gt": gt,  # no views in LASO
        "poses": pose[None].astype(np.float32),
    }
    record = {
        "id": cid, "split": split, "pair": "", "affordance": None, "scene": "object", "shape_id": sid,
        "laso_split": laso_split,
        "instances": [{"slot": 0, "category": category, "role": "target", "scale": 1.0, "yaw": 0.0,
                       "xy": [0.0, 0.0], "parts": ["whole"], "n_points": n, "n_partial": n,
                       "source": f"laso:{sid}", "laso_class": cls}],
        "regions": regions,
        "n_queries": len(queries),
    }
    return arrays, record, queries


def import_laso(laso: str | Path, setting: str, out: str | Path, up_axis: str = "y", progress: bool = True,
                shard_size: int = SHARD_SIZE) -> dict:
    """Convert the LASO release folder `laso` of `setting` into a benchmark folder `out`; returns its manifest.

    `out` is replaced when it holds a previous benchmark and refused when it holds anything else.
    """
    if setting not in SETTINGS:
        raise ValueError(f"setting must be one of {SETTINGS}, got {setting!r}")
    if up_axis not in UP_AXES:
        raise ValueError(f"up axis must be one of {UP_AXES}, got {up_axis!r}")
    root, final = Path(laso), Path(out)
    splits = release_splits(root)
    _check_output(final)
    questions = read_questions(root / QUESTION_FILE)
    target = {"train": "train", "val": "val", "test": "test_seen" if setting == "seen" else "test_unseen"}
    partition = {"train": "seen", "val": "seen", "test": setting}
    t0 = time.perf_counter()
    tmp = final.with_name(f".{final.name}.partial")
    if tmp.exists():
        shutil.rmtree(tmp)
    (tmp / "shards").mkdir(parents=True)
    compositions: list[dict] = []
    queries: list[dict] = []
    shard: dict[str, np.ndarray] = {}
    shard_names: list[str] = []
    combos: dict[str, set[tuple[str, str]]] = {}
    files = {QUESTION_FILE: _sha256(root / QUESTION_FILE)}

    def flush() -> None:
        if shard:
            name = f"shards/shard_{len(shard_names):05d}.npz"
            np.savez_compressed(tmp / name, **shard)
            shard_names.append(name)
            shard.clear()

    try:
        for split in splits:
            for kind in ("anno", "objects"):
                files[f"{kind}_{split}.pkl"] = _sha256(root / f"{kind}_{split}.pkl")
            by_shape, objects = read_split(root, split)
            combos[split] = {(c, a) for rows in by_shape.values() for c, a, _ in rows}
            numbers = _question_numbers(split, combos[split], questions)
            for j, (sid, rows) in enumerate(tqdm(by_shape.items(), desc=f"import LASO {split}",
                                                 disable=not progress, unit="shape")):
                cid = f"laso_{split}_{j:06d}"
                cloud = to_table_frame(_cloud(split, sid, objects[sid]), up_axis)
                arrays, record, qs = _shape_composition(cid, split, target[split], partition[split], sid, rows,
                                                        cloud, questions, numbers)
                for key, val in arrays.items():
                    shard[f"{cid}/{key}"] = val
                record["shard"] = f"shards/shard_{len(shard_names):05d}.npz"
                compositions.append(record)
                queries.extend(qs)
                if (j + 1) % shard_size == 0:
                    flush()
            flush()
        for i, q in enumerate(queries):
            q["id"] = f"q{i:07d}"
        _write(tmp, compositions, queries)
        unseen = sorted(combos.get("test", set()) - combos.get("train", set()))
        manifest = _manifest(root, setting, up_axis, splits, target, files, compositions, queries, shard_names,
                             unseen, time.perf_counter() - t0)
        (tmp / "manifest.json").write_text(json.dumps(manifest, indent=1))
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    publish(tmp, final)
    return manifest


def _write(folder: Path, compositions: list[dict], queries: list[dict]) -> None:
    with open(folder / "compositions.jsonl", "w") as f:
        f.writelines(json.dumps(c) + "\n" for c in compositions)
    key_order = ["id", "composition", "split", "text", "affordance", "target_instance", "kind"]
    with open(folder / "queries.jsonl", "w") as f:
        f.writelines(json.dumps({k: q[k] for k in key_order} | {k: v for k, v in q.items() if k not in key_order})
                     + "\n" for q in queries)
    cats: dict[str, dict] = {}
    for c in compositions:
        inst = c["instances"][0]
        entry = cats.setdefault(inst["category"], {
            "name": inst["category"], "names": [inst["category"]], "synonyms": [], "parts": {"whole": []},
            "affordances": [], "hold_affordance": None, "scene": "object", "primary": [],
            "laso_class": inst["laso_class"], "in_vocabulary": inst["category"] in CATEGORY_INDEX})
        for r in c["regions"]:
            if r["affordance"] not in entry["affordances"]:
                entry["affordances"].append(r["affordance"])
                entry["parts"]["whole"].append(r["affordance"])
    doc = {"format_version": FORMAT_VERSION,
           "affordances": sorted({r["affordance"] for c in compositions for r in c["regions"]}),
           "categories": sorted(cats.values(), key=lambda e: e["name"]), "pairs": [], "laso": mapping_table()}
    (folder / "categories.json").write_text(json.dumps(doc, indent=1))


def _manifest(root: Path, setting: str, up_axis: str, splits: list[str], target: dict[str, str],
              files: dict[str, str], compositions: list[dict], queries: list[dict], shard_names: list[str],
              unseen: list[tuple[str, str]], seconds: float) -> dict:
    templates: dict[str, set[str]] = defaultdict(set)
    for q in queries:
        templates[q["split"]].add(q["template"])
    return {
        "format_version": FORMAT_VERSION,
        "name": f"laso-{setting}",
        "size": f"laso_{setting}",
        "seed": None,
        "settings": {
            "source": "LASO (Li et al., CVPR 2024), the release format of yl3800/LASO",
            "laso_dir": str(root.resolve()), "setting": setting, "files_sha256": files,
            "splits": {s: target[s] for s in splits},
            "questions": {s: sorted(t, key=lambda x: int(x[8:])) for s, t in templates.items()},
            "up_axis": up_axis, "units": "the release's (normalised shapes, not metres)",
            "points_dtype": "float16", "gt_dtype": "float16",
            "partial_view": "none in LASO: pv_* arrays are copies of the full cloud",
            "mapping": mapping_table(),
        },
        "counts": {
            "compositions": len(compositions), "queries": len(queries), "negatives": 0, "pairs": 0,
            "categories": len({c["instances"][0]["category"] for c in compositions}),
            "affordances": len({q["affordance"] for q in queries}),
            "categories_outside_vocabulary": sorted({c["instances"][0]["category"] for c in compositions}
                                                    - set(CATEGORY_INDEX)),
            "affordances_outside_vocabulary": sorted({q["affordance"] for q in queries} - set(AFFORDANCE_INDEX)),
            "test_combinations_not_in_train": [list(x) for x in unseen],
        },
        "splits": split_stats(compositions, queries),
        "shards": shard_names,
        "generation_seconds": round(seconds, 2),
        "workers": 1,
    }


def setting_warning(manifest: dict) -> str | None:
    """A line for the user when the release's test set does not look like its --setting, else None."""
    unseen = manifest["counts"]["test_combinations_not_in_train"]
    splits = manifest["settings"]["splits"]
    if "train" not in splits or "test" not in splits:
        return None
    setting = manifest["settings"]["setting"]
    if setting == "unseen" and not unseen:
        return ("warning: --setting unseen, but every (class, affordance) of the test set also occurs in "
                "training: is this the seen setting's folder?")
    if setting == "seen" and unseen:
        return (f"warning: --setting seen, but {len(unseen)} (class, affordance) combinations of the test set "
                "never occur in training: is this the unseen setting's folder?")
    return None
