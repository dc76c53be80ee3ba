"""Scenes for compass-sim-grasp: the procedural benchmark's compositions, or objects from a folder.

A scene is a settled pybullet World, a camera above it and the intents to try, each naming the object it
should select. Procedural scenes are compass-render-scene's compositions (test_seen tabletop scenes
with a confusing pair, the pair intents of the recording); folder scenes draw a few objects from a
folder of URDFs or meshes, give those whose name maps to a benchmark category an intent from that
category's seen purposes, and place them at random on the table.
"""

from __future__ import annotations

import re
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import open3d as o3d
import pybullet as pb
from compass_common.camera import Intrinsics
from compass_perception.benchmark.generate import compose_scene
from compass_perception.benchmark.queries import ACTION_TEMPLATES, default_filter, render
from compass_perception.benchmark.real_objects import DEFAULT_ANNOTATIONS, RealObject, build_real, load_annotations
from compass_perception.benchmark.render import look_at
from compass_perception.benchmark.sampling import place
from compass_perception.benchmark.vocabulary import CATEGORIES
from compass_perception.render_scene import DEFAULT_INTRINSICS, TABLE_COLOUR, choose_plan, part_colour, scene_intents

from compass_bringup.sim.world import World

MESH_SUFFIXES = (".obj", ".ply", ".stl")
#: Density (kg/m^3) of the convex volume for meshes without a mass: light plastic / wood ware.
DENSITY = 300.0
MIN_MASS, MAX_MASS = 0.03, 1.0


@dataclass
class Intent:
    """An intent of a scene and the object it should select (index into world.objects)."""

    text: str
    target: int
    affordance: str


@dataclass
class Scene:
    """A settled world, its camera (camera-to-world, OpenCV axes) and intrinsics, and its intents.

    `build` makes the settled world anew: bullet's saveState/restoreState leaves contact caches behind,
    so every grasp runs in a world rebuilt by the same calls (the same seed gives the same physics).
    """

    build: Callable[[], World]
    camera: np.ndarray
    intrinsics: Intrinsics
    intents: list[Intent]
    description: dict
    world: World
    dirty: bool = False  # the world has been stepped since it settled

    def reset(self) -> World:
        """Close the world and build it again, settled, exactly as it was first built."""
        self.world.close()
        self.world = self.build()
        self.dirty = False
        return self.world

    def settled(self) -> World:
        """The world as it settled (rebuilt only when something has moved it since)."""
        return self.reset() if self.dirty else self.world


def mass_of(vertices: np.ndarray) -> float:
    """Mass from the convex volume at DENSITY, clipped to [MIN_MASS, MAX_MASS]."""
    from scipy.spatial import ConvexHull

    try:
        vol = ConvexHull(vertices).volume
    except Exception:  # noqa: BLE001 - flat or degenerate meshes: fall back to the smallest mass
        vol = 0.0
    return float(np.clip(vol * DENSITY, MIN_MASS, MAX_MASS))


def aim_camera(world: World, rng: np.random.Generator, intr: Intrinsics, zoom_out: float = 1.0) -> np.ndarray:
    """Camera-to-world pose 55-70 degrees above the table, far enough to see every object's bounds."""
    boxes = [world.aabb(o.body) for o in world.objects]
    lo = np.min([b[0] for b in boxes], axis=0)
    hi = np.max([b[1] for b in boxes], axis=0)
    target = np.r_[(lo[:2] + hi[:2]) / 2, 0.3 * np.median([b[1][2] for b in boxes])]
    extent = float(np.linalg.norm(hi - lo)) / 2
    half_fov = np.arctan(intr.height / 2 / intr.fy)
    elev, azim = np.radians(rng.uniform(55, 70)), rng.uniform(0, 2 * np.pi)
    dist = max(0.45, extent / np.tan(half_fov) * rng.uniform(1.05, 1.15)) * zoom_out
    eye = target + dist * np.array([np.cos(elev) * np.cos(azim), np.cos(elev) * np.sin(azim), np.sin(elev)])
    return look_at(eye, target)


def frame_scene(world: World, seed: int, intr: Intrinsics) -> np.ndarray:
    """A camera that sees every object whole (backs off until no object touches the image border)."""
    zoom = 1.0
    for _ in range(10):
        cam = aim_camera(world, np.random.default_rng([seed, 4242]), intr, zoom)
        seen = world.render(cam, intr).body
        border = np.concatenate([seen[0], seen[-1], seen[:, 0], seen[:, -1]])
        if not np.isin(border, [o.body for o in world.objects]).any():
            return cam
        zoom *= 1.15
    return cam


def procedural_scene(seed: int, folder: Path, intr: Intrinsics = DEFAULT_INTRINSICS) -> Scene:
    """compass-render-scene's composition of `seed` in physics, with its two pair intents."""
    plan = choose_plan(seed)
    layout = compose_scene(plan)
    half = float(np.abs(layout.xy - layout.xy.mean(0)).max() + layout.radii.max() + 0.25)

    def build() -> World:
        world = World(folder, table_half=half, table_centre=layout.xy.mean(0), table_colour=TABLE_COLOUR)
        for cat, parts in zip(layout.categories, layout.world, strict=True):
            names = list(CATEGORIES[cat].parts)
            world.add_mesh_object(cat, cat, [(n, m.v + [0, 0, 0.001], m.f) for n, m in zip(names, parts, strict=True)],
                                  [part_colour(cat, n) for n in names], mass_of(np.concatenate([m.v for m in parts])))
        world.settle()
        return world

    world = build()
    intents = [Intent(i.text, i.target_instance, i.affordance) for i in scene_intents(plan, layout)
               if i.target_instance >= 0]
    desc = {"kind": "procedural", "seed": seed, "composition": plan.index, "pair": plan.pair,
            "objects": layout.categories}
    return Scene(build, frame_scene(world, seed, intr), intr, intents, desc, world)


# ---------------------------------------------------------------------- folders of real objects
@dataclass(frozen=True)
class ObjectEntry:
    """A loadable object of a folder: a URDF or a mesh file, and its annotation (category, parts) if any."""

    name: str
    path: Path
    annotation: RealObject | None

    @property
    def category(self) -> str | None:
        """The annotated benchmark category (None: a distractor no intent asks for)."""
        return self.annotation.category if self.annotation else None


def _loadable(folder: Path) -> Path | None:
    urdfs = sorted(folder.glob("*.urdf"))
    if urdfs:
        return urdfs[0]
    meshes = [m for x in MESH_SUFFIXES for m in sorted(folder.glob(f"*{x}"))
              if "point-cloud" not in m.name and "reconstructed" not in m.name]
    return meshes[0] if meshes else None


def scan_objects(folder: Path, annotations: Path = DEFAULT_ANNOTATIONS) -> list[ObjectEntry]:
    """Objects under `folder` (sub-folders, one level of grouping allowed, or loose files), annotated by name.

    An object folder holds a URDF (loaded as it is) or a mesh; its annotation is the entry of
    `annotations` (benchmark/real_objects.json form) whose path lies in a folder of the same name.
    """
    folder = Path(folder)
    if not folder.is_dir():
        raise FileNotFoundError(f"objects folder {folder} does not exist")
    by_dir = {Path(o.path).parent.name: o for o in load_annotations(annotations)}
    found = []
    for p in sorted(folder.iterdir()):
        if p.is_dir():
            own = _loadable(p)
            inner = [(q, _loadable(q)) for q in sorted(p.iterdir()) if q.is_dir()] if own is None else []
            found += [(p, own)] if own else [(q, f) for q, f in inner if f]
        elif p.suffix.lower() in (".urdf", *MESH_SUFFIXES):
            found.append((p.with_suffix(""), p))
    if not found:
        raise ValueError(f"no URDF or mesh ({', '.join(MESH_SUFFIXES)}) found in {folder}")
    return [ObjectEntry(d.name, f, by_dir.get(d.name)) for d, f in found]


def load_mesh_parts(entry: ObjectEntry) -> list[tuple[str, np.ndarray, np.ndarray]]:
    """Parts (name, V, F) of a mesh object in metres, resting on z = 0: the annotation's parts, else one."""
    key = str(entry.path)
    if key not in _MESH_PARTS:
        _MESH_PARTS[key] = _read_mesh_parts(entry)
    return _MESH_PARTS[key]


_MESH_PARTS: dict[str, list] = {}  # per process: scenes are rebuilt for every grasp


def _read_mesh_parts(entry: ObjectEntry) -> list[tuple[str, np.ndarray, np.ndarray]]:
    if entry.annotation is not None:
        root = entry.path.parents[len(Path(entry.annotation.path).parts) - 1]
        if (root / entry.annotation.path).is_file():
            return [(n, m.v, m.f) for n, m in build_real(entry.annotation, root).items()]
    mesh = o3d.io.read_triangle_mesh(str(entry.path))
    if len(mesh.triangles) == 0:
        raise ValueError(f"{entry.path} has no triangles")
    if len(mesh.triangles) > 20000:
        mesh = mesh.simplify_quadric_decimation(20000)
    v = np.asarray(mesh.vertices, float)
    v = v * (0.001 if np.ptp(v, axis=0).max() > 1.5 else 1.0)  # CAD exports in millimetres
    centred = v - v.mean(0)
    rot = np.linalg.svd(centred, full_matrices=False)[2]
    rot[2] *= np.sign(np.linalg.det(rot))
    v = centred @ rot.T  # principal axes: the thinnest direction becomes z (lying flat)
    v[:, 2] -= v[:, 2].min()
    return [("body", v, np.asarray(mesh.triangles, int))]


def _mass_file(entry: ObjectEntry) -> float | None:
    inertia = entry.path.parent / "Inertia.yaml"  # the workshop tools' measured masses
    m = re.search(r"MASS:\s*([0-9.eE+-]+)", inertia.read_text()) if inertia.is_file() else None
    return float(m.group(1)) if m else None


def _yaw_quat(yaw: float) -> list[float]:
    return [0.0, 0.0, float(np.sin(yaw / 2)), float(np.cos(yaw / 2))]


def folder_scene(seed: int, entries: list[ObjectEntry], folder: Path, n_objects: int = 3,
                 intr: Intrinsics = DEFAULT_INTRINSICS, categories: frozenset[str] | None = None) -> Scene:
    """`n_objects` objects of `entries` drawn by `seed` (at least one with a category), placed and settled.

    Each object with a category no other object in the scene shares gets one intent, phrased from one of
    its category's seen purposes (the benchmark's action templates, names filtered out). With
    `categories`, the first object is drawn from those categories and only their objects get intents (the
    others stand beside them as clutter).
    """
    rng = np.random.default_rng([seed, 28])
    with_cat = [e for e in entries if e.category and (categories is None or e.category in categories)]
    if not with_cat:
        wanted = "a category" if categories is None else f"a category of {sorted(categories)}"
        raise ValueError(f"no object of the folder has an annotation with {wanted}; pass --annotations")
    first = with_cat[rng.integers(len(with_cat))]
    rest = [e for e in entries if e.name != first.name]
    chosen = [first] + [rest[i] for i in rng.choice(len(rest), min(n_objects - 1, len(rest)), replace=False)]
    colours = rng.integers(60, 230, size=(len(chosen), 3))
    yaws = rng.uniform(0, 2 * np.pi, size=len(chosen))
    place_seed = int(rng.integers(2**31))

    def load(world: World) -> list[tuple[np.ndarray, np.ndarray]]:
        """Every object into `world`, away from the table; returns their bounds."""
        for k, e in enumerate(chosen):
            far = [3.0 * (k + 1), 0.0, 0.5]
            if e.path.suffix.lower() == ".urdf":
                world.add_urdf_object(e.name, e.category, e.path, far, _yaw_quat(yaws[k]))
                continue
            c, s_ = np.cos(yaws[k]), np.sin(yaws[k])
            rot = np.array([[c, -s_, 0], [s_, c, 0], [0, 0, 1]])
            parts = [(n, pv @ rot.T, pf) for n, pv, pf in load_mesh_parts(e)]
            allv = np.concatenate([p[1] for p in parts])
            world.add_mesh_object(e.name, e.category, parts, [colours[k]] * len(parts),
                                  _mass_file(e) or mass_of(allv), position=far)
        return [world.aabb(o.body) for o in world.objects]

    probe = World(folder / "probe")
    radii = np.array([float(np.linalg.norm(hi[:2] - lo[:2]) / 2) for lo, hi in load(probe)])
    probe.close()
    place_rng = np.random.default_rng(place_seed)
    # the most compact of several draws: a camera that sees them all stays close enough to see detail
    xy = min((place(list(radii), place_rng, gap=0.02) for _ in range(20)),
             key=lambda q: float((np.linalg.norm(q, axis=1) + radii).max()))
    half = float((np.abs(xy).max(axis=1) + radii).max()) + 0.25

    def build() -> World:
        world = World(folder, table_half=half, table_colour=TABLE_COLOUR)
        boxes = load(world)
        for o, (lo, hi), p in zip(world.objects, boxes, xy, strict=True):
            pos, quat = pb.getBasePositionAndOrientation(o.body, physicsClientId=world.client)
            centre = (lo + hi) / 2
            new = np.array(pos) + [p[0] - centre[0], p[1] - centre[1], 0.002 - lo[2]]
            pb.resetBasePositionAndOrientation(o.body, list(new), quat, physicsClientId=world.client)
        world.settle()
        return world

    world = build()
    cats = [o.category for o in world.objects]
    leak = default_filter()
    intents = []
    for k, cat in enumerate(cats):
        if cat is None or cats.count(cat) > 1 or not CATEGORIES[cat].purposes:
            continue
        if categories is not None and cat not in categories:
            continue
        aff = sorted(CATEGORIES[cat].purposes)[rng.integers(len(CATEGORIES[cat].purposes))]
        purposes = CATEGORIES[cat].purposes[aff].seen
        for _ in range(50):
            text = render(rng, ACTION_TEMPLATES["seen"][rng.integers(len(ACTION_TEMPLATES["seen"]))],
                          purposes[rng.integers(len(purposes))], "seen")
            if not leak.leaks(text):
                intents.append(Intent(text, k, aff))
                break
    desc = {"kind": "folder", "seed": seed, "objects": [e.name for e in chosen], "categories": cats}
    return Scene(build, frame_scene(world, seed, intr), intr, intents, desc, world)
