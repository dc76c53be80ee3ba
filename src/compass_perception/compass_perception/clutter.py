"""Cluttered tabletop frames with ground-truth instance masks, for measuring segmentation.

Each frame piles 4-8 objects on a table so that they touch and occlude each other: procedural objects
(`benchmark.meshes.build_object`) and, when mesh files are given, real scanned meshes (household
textured/collision .obj, tools_parts mesh.ply; millimetre files are rescaled). Objects are placed one
by one against the pile (each slid towards a placed one until its footprint is 0-4 mm from the pile's),
with random yaw; some frames add a wall behind the table (a plane larger than the table in view) and a
robot arm reaching in from the side, neither of which is an object. Depth is ray-cast (render_scene's
`raycast`) at 1280x720 and degraded like a RealSense D435 (`realsense_noise`): stereo shadows and
dropout at depth edges, flying pixels, depth-dependent noise, disparity quantisation and 1 mm steps.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from compass_common.camera import Intrinsics

from compass_perception.benchmark.meshes import Mesh, box, build_object, cylinder
from compass_perception.benchmark.render import look_at
from compass_perception.render_scene import TABLE_COLOUR, part_colour, raycast, shade

#: A RealSense-D435-like colour stream at 1280x720.
HD_INTRINSICS = Intrinsics(fx=910.0, fy=910.0, cx=639.5, cy=359.5, width=1280, height=720)
#: Procedural categories that fit on a table and are not furniture.
TABLE_CATEGORIES = ("mug", "cup", "bowl", "spoon", "bottle", "knife", "fork", "scissors", "hammer", "screwdriver",
                    "wrench", "pliers", "kettle", "teapot", "sponge", "brush", "spatula", "remote_control",
                    "computer_mouse", "smartphone", "jar", "vase", "soda_can", "plate", "pitcher")
_OBJECT_COLOURS = np.array([
    [200, 60, 50], [60, 120, 200], [240, 180, 40], [70, 160, 90], [150, 80, 170], [230, 120, 40],
    [90, 190, 200], [120, 120, 130], [210, 90, 150], [40, 60, 90], [180, 200, 80], [140, 90, 60],
    [245, 245, 240], [30, 30, 35],
], np.float64)
WALL_COLOUR = np.array([225, 225, 215], np.float64)
ARM_COLOUR = np.array([90, 95, 105], np.float64)
#: Instance ids of the ground truth: objects are 0..K-1.
TABLE_ID, OTHER_ID = -1, -2


@dataclass
class ClutterObject:
    """One object resting at z = 0: mesh (table frame) and per-triangle colours (F, 3)."""

    name: str
    mesh: Mesh
    colours: np.ndarray


@dataclass
class ClutterFrame:
    """A rendered frame and its ground truth.

    rgb (H,W,3) uint8, depth_m (H,W) float32 (sensor-like, NaN invalid), depth_clean (the ray-cast depth),
    instance (H,W) int16 (object k, -1 table, -2 anything else), the objects' names, camera-to-table pose.
    """

    rgb: np.ndarray
    depth_m: np.ndarray
    depth_clean: np.ndarray
    instance: np.ndarray
    intrinsics: Intrinsics
    names: list[str]
    camera_to_table: np.ndarray
    wall: bool
    arm: bool


def find_meshes(folder: Path) -> list[Path]:
    """Mesh files under a data folder: household/*/textured.obj (else collision.obj), tools_parts/*/mesh.ply."""
    out = []
    for obj_dir in sorted((folder / "household").glob("*/")):
        for name in ("textured.obj", "collision.obj"):
            if (obj_dir / name).is_file():
                out.append(obj_dir / name)
                break
    out += sorted((folder / "tools_parts").glob("*/mesh.ply"))
    return out


def load_mesh_object(path: Path, rng: np.random.Generator) -> ClutterObject:
    """A real mesh file as a ClutterObject resting on z = 0, centred in xy (tools lie on their flattest side)."""
    import open3d as o3d

    raw = o3d.io.read_triangle_mesh(str(path))
    v, f = np.asarray(raw.vertices, np.float64), np.asarray(raw.triangles, np.int32)
    if len(v) < 4 or len(f) < 4:
        raise ValueError(f"mesh {path} has no usable triangles")
    if np.ptp(v, axis=0).max() > 3.0:  # tools_parts meshes are in millimetres
        v = v * 1e-3
    if path.suffix == ".ply":  # no up axis is recorded: lay the tool on its flattest side
        centred = v - v.mean(axis=0)
        axes = np.linalg.eigh(centred.T @ centred)[1]  # ascending variance: the smallest goes to z
        v = centred @ axes[:, [2, 1, 0]]
        if np.linalg.det(axes[:, [2, 1, 0]]) < 0:
            v[:, 0] = -v[:, 0]
    if raw.has_vertex_colors():
        colours = np.asarray(raw.vertex_colors)[f].mean(axis=1) * 255.0
    else:
        colours = np.tile(_OBJECT_COLOURS[rng.integers(len(_OBJECT_COLOURS))], (len(f), 1))
    return ClutterObject(path.parent.name, Mesh(v, f), colours)


def procedural_object(category: str, rng: np.random.Generator) -> ClutterObject:
    """A procedural instance of `category`, parts coloured as compass-render-scene colours them."""
    parts = build_object(category, rng)
    colours = np.concatenate([np.tile(part_colour(category, name), (len(m.f), 1)) for name, m in parts.items()])
    return ClutterObject(category, Mesh.concat(list(parts.values())), colours)


def _surface_xy(mesh: Mesh, rng: np.random.Generator, n: int = 6000) -> np.ndarray:
    """(n + V, 2) xy of area-weighted random surface points and the vertices."""
    area = mesh.areas()
    tri = rng.choice(len(area), size=n, p=area / area.sum())
    a, b = rng.random((2, n, 1))
    flip = a + b > 1
    a, b = np.where(flip, 1 - a, a), np.where(flip, 1 - b, b)
    v = mesh.v[mesh.f[tri]]
    pts = v[:, 0] + a * (v[:, 1] - v[:, 0]) + b * (v[:, 2] - v[:, 0])
    return np.concatenate([pts[:, :2], mesh.v[:, :2]])


def place_touching(objects: list[ClutterObject], rng: np.random.Generator, cell: float = 0.003) -> list[Mesh]:
    """World meshes of the objects, each slid against the pile (random yaw) until its footprint is clear.

    Footprints are `cell`-metre occupancy grids of surface samples; the pile's is grown by one cell, so
    neighbours end up 0 to 2 cells apart: touching, for a depth camera.
    """
    from compass_perception.benchmark.meshes import rot_z

    half = 400  # cells from the grid's centre to its edge (2.4 m at 3 mm)
    taken = np.zeros((2 * half, 2 * half), bool)
    placed: list[Mesh] = []
    centres = []
    for obj in objects:
        mesh = obj.mesh.transformed(rot_z(rng.uniform(0, 2 * np.pi)))
        ij = np.unique(np.floor(_surface_xy(mesh, rng) / cell).astype(np.int64), axis=0)
        offset = np.zeros(2, np.int64)
        if placed:
            anchor = centres[int(rng.integers(len(centres)))]
            direction = rng.normal(size=2)
            direction /= np.linalg.norm(direction)
            for step in range(half):  # slide out from the anchor one cell at a time until it is clear
                offset = np.round(anchor + step * direction).astype(np.int64)
                cells = np.clip(ij + offset + half, 0, 2 * half - 1)
                if not taken[cells[:, 0], cells[:, 1]].any():
                    break
        cells = np.clip(ij + offset + half, 0, 2 * half - 1)
        for di in (-1, 0, 1):
            for dj in (-1, 0, 1):
                taken[np.clip(cells[:, 0] + di, 0, 2 * half - 1), np.clip(cells[:, 1] + dj, 0, 2 * half - 1)] = True
        placed.append(mesh.transformed(t=np.r_[offset * cell, 0.0]))
        centres.append(offset.astype(np.float64))
    return placed


def robot_arm(table_centre: np.ndarray, side: np.ndarray, height: float) -> Mesh:
    """A robot-arm-like chain reaching from beyond the table's side down to `height` above its centre area."""
    base = table_centre + side * 0.55
    elbow = table_centre + side * 0.35
    tip = table_centre + side * 0.15
    upper = _segment(np.r_[base, 0.65], np.r_[elbow, 0.45], 0.045)
    fore = _segment(np.r_[elbow, 0.45], np.r_[tip, height + 0.08], 0.035)
    hand = box(0.06, 0.08, 0.08, c=(tip[0], tip[1], height + 0.04))
    return Mesh.concat([upper, fore, hand])


def _segment(a: np.ndarray, b: np.ndarray, r: float) -> Mesh:
    """A cylinder of radius r from a to b."""
    axis = b - a
    length = float(np.linalg.norm(axis))
    z = axis / length
    x = np.cross(z, [0.0, 0.0, 1.0]) if abs(z[2]) < 0.99 else np.array([1.0, 0.0, 0.0])
    x /= np.linalg.norm(x)
    rot = np.stack([x, np.cross(z, x), z], axis=1)
    return cylinder(r, length).transformed(rot, a)


def realsense_noise(depth: np.ndarray, intr: Intrinsics, rng: np.random.Generator, baseline: float = 0.05,
                    subpixel: float = 0.08, edge_dropout: float = 0.5, flying: float = 0.3) -> np.ndarray:
    """Depth (H,W) float32 metres (NaN invalid) as a D435-like stereo camera would report `depth` (0 = no hit).

    Stereo shadows (background pixels the second imager cannot see beside a nearer edge), dropout of
    `edge_dropout` of the pixels at depth edges, flying pixels (`flying` of the edge pixels take a depth
    between the two sides), Gaussian noise growing with z^2 (the disparity error of `subpixel` pixels),
    disparity quantisation to 1/8 px, 1 mm output steps and 0.3% random holes.
    """
    z = np.where(depth > 0, depth, np.nan).astype(np.float64)
    fb = intr.fx * baseline
    disp = np.where(np.isfinite(z), fb / np.where(np.isfinite(z), z, 1.0), 0.0)
    shadow = np.zeros(z.shape, bool)
    for k in range(1, 40):  # a nearer surface k px to the right hides this pixel from the second imager
        shadow[:, :-k] |= disp[:, k:] - disp[:, :-k] > k
    filled = np.where(np.isfinite(z), z, 0.0)
    near = np.minimum.reduce([np.roll(filled, s, axis=a) for a in (0, 1) for s in (-1, 1)])
    far = np.maximum.reduce([np.roll(filled, s, axis=a) for a in (0, 1) for s in (-1, 1)])
    edge = np.isfinite(z) & (far - np.where(near > 0, near, far) > 0.01)
    out = z.copy()
    fly = edge & (rng.random(z.shape) < flying)
    out[fly] = near[fly] + rng.random(int(fly.sum())) * (far[fly] - near[fly])
    sigma_d = subpixel / 3.0
    noisy_disp = fb / out + rng.normal(0.0, sigma_d, z.shape) + 0.3 * sigma_d * _smooth_noise(z.shape, rng)
    noisy_disp = np.round(noisy_disp * 8.0) / 8.0
    with np.errstate(divide="ignore", invalid="ignore"):
        out = np.round(fb / noisy_disp, 3)
    drop = shadow | (edge & ~fly & (rng.random(z.shape) < edge_dropout)) | (rng.random(z.shape) < 0.003)
    out[drop | ~np.isfinite(out) | (out <= 0)] = np.nan
    return out.astype(np.float32)


def _smooth_noise(shape: tuple[int, int], rng: np.random.Generator) -> np.ndarray:
    """Unit-variance low-frequency noise (H, W) (the wavy error of stereo matching)."""
    import cv2

    coarse = rng.normal(size=(shape[0] // 40 + 2, shape[1] // 40 + 2)).astype(np.float32)
    return cv2.resize(coarse, (shape[1], shape[0]), interpolation=cv2.INTER_CUBIC)


def render_clutter(seed: int, meshes: list[Path] | None = None, intr: Intrinsics = HD_INTRINSICS,
                   min_objects: int = 4, max_objects: int = 8, real_share: float = 0.5,
                   distractors: bool = True) -> ClutterFrame:
    """One cluttered frame, deterministic in `seed` (and the mesh list).

    `real_share` of the objects come from `meshes` (when given), the rest from TABLE_CATEGORIES.
    With `distractors`, a third of the frames get a wall behind the table, a third a robot arm.
    """
    rng = np.random.default_rng([seed, 2718])
    objects = []
    for _ in range(int(rng.integers(min_objects, max_objects + 1))):
        if meshes and rng.random() < real_share:
            objects.append(load_mesh_object(meshes[int(rng.integers(len(meshes)))], rng))
        else:
            objects.append(procedural_object(TABLE_CATEGORIES[int(rng.integers(len(TABLE_CATEGORIES)))], rng))
    world = place_touching(objects, rng)
    allv = np.concatenate([m.v for m in world])
    centre = (allv[:, :2].min(axis=0) + allv[:, :2].max(axis=0)) / 2
    extent = float(np.linalg.norm(allv[:, :2] - centre, axis=1).max())
    elev, azim = np.radians(rng.uniform(40, 70)), rng.uniform(0, 2 * np.pi)
    dist = max(0.45, extent / np.tan(np.arctan(intr.height / 2 / intr.fy)) * rng.uniform(1.05, 1.25))
    target = np.r_[centre, 0.03]
    view_dir = np.array([np.cos(elev) * np.cos(azim), np.cos(elev) * np.sin(azim), np.sin(elev)])
    cam = look_at(target + dist * view_dir, target)
    table = box(1.2, 1.2, 0.03, c=(centre[0], centre[1], -0.015))
    extra, extra_colours = [], []
    wall = arm = False
    if distractors:
        kind = int(rng.integers(3))
        away = -view_dir[:2] / np.linalg.norm(view_dir[:2])  # from the camera across the table
        if kind == 1:  # a wall at the table's far edge, wider and taller than the table in view
            wall = True
            c = centre + away * 0.6
            extra.append(box(2.5, 2.5, 1.5, c=(c[0] + away[0] * 1.25, c[1] + away[1] * 1.25, 0.6)))
            extra_colours.append(WALL_COLOUR)
        elif kind == 2:
            arm = True
            side = np.array([-away[1], away[0]]) * (1 if rng.random() < 0.5 else -1)
            top = float(allv[:, 2].max())  # the hand hovers above the pile, it does not pass through it
            extra.append(robot_arm(centre, side, top + float(rng.uniform(0.03, 0.1))))
            extra_colours.append(ARM_COLOUR)
    hit, depth, gid, pid, normals = raycast([*world, table, *extra], cam, intr)
    n_obj = len(world)
    instance = np.full(depth.shape, OTHER_ID, np.int16)
    albedo = np.zeros((*depth.shape, 3))
    for k, obj in enumerate(objects):
        sel = hit & (gid == k)
        instance[sel] = k
        albedo[sel] = obj.colours[pid[sel]]
    instance[hit & (gid == n_obj)] = TABLE_ID
    albedo[hit & (gid == n_obj)] = TABLE_COLOUR
    for j, colour in enumerate(extra_colours):
        albedo[hit & (gid == n_obj + 1 + j)] = colour
    rgb = shade(albedo, normals, hit, cam, rng)
    clean = np.where(hit, depth, np.nan).astype(np.float32)
    noisy = realsense_noise(np.where(hit, depth, 0.0), intr, rng)
    return ClutterFrame(rgb, noisy, clean, instance, intr, [o.name for o in objects], cam, wall, arm)
