"""`compass-render-scene`: render a benchmark composition on a table as an RGB-D rosbag2 recording.

A camera above the table (realistic 640x480 intrinsics, elevation and distance drawn from the seed) sees
the composition; open3d's RaycastingScene gives depth, per-pixel instance ids and normals, and the image
is shaded from per-part colours. The bag (mcap) holds /camera/color/image_raw (rgb8),
/camera/color/camera_info, /camera/depth/image_raw (16UC1, mm) and /intent (latched), so it replays into
the stack like a real camera recording. Beside the bag's files, ground_truth.json (objects, poses,
camera, the target of every intent) and ground_truth.npz (instance mask; per object, its visible points
`object_k` and its whole surface `surface_k` in the camera frame) say what the stack should find.
ROS-free: messages are written with rosbags.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import open3d as o3d
from compass_common.camera import Intrinsics

from compass_common import topics
from compass_perception.backproject import backproject_pixels
from compass_perception.bagfile import BagWriter, make_qos
from compass_perception.benchmark.generate import SPLIT_PARTITION, Plan, SceneLayout, compose_scene, make_plans
from compass_perception.benchmark.meshes import Mesh, box
from compass_perception.benchmark.queries import QuerySampler
from compass_perception.benchmark.render import look_at
from compass_perception.benchmark.sampling import sample_surface
from compass_perception.benchmark.vocabulary import CATEGORIES, PAIRS_BY_NAME

#: A RealSense-D435-like colour camera (OpenCV centre convention, see camera.py).
DEFAULT_INTRINSICS = Intrinsics(fx=615.0, fy=615.0, cx=319.5, cy=239.5, width=640, height=480)
FRAME_ID = "camera_color_optical_frame"
BASE_STAMP_NS = 1_700_000_000 * 10**9
TABLE_COLOUR = np.array([196, 168, 128], np.float64)
_PALETTE = np.array([
    [200, 60, 50], [60, 120, 200], [240, 180, 40], [70, 160, 90], [150, 80, 170], [230, 120, 40],
    [90, 190, 200], [120, 120, 130], [210, 90, 150], [40, 60, 90], [180, 200, 80], [140, 90, 60],
], np.float64)


@dataclass
class RenderedView:
    """One rendered frame: rgb (H,W,3) uint8, depth_m (H,W) float32 (NaN = no hit), instance (H,W) int16.

    instance holds the object's slot k, -1 for the table and -2 for background.
    """

    rgb: np.ndarray
    depth_m: np.ndarray
    instance: np.ndarray


@dataclass
class SceneIntent:
    """An intent of the recording and what it should select (-1 target = the stack should abstain)."""

    text: str
    kind: str
    target_instance: int
    target_category: str | None
    affordance: str
    start_s: float = 0.0


@dataclass
class SceneRecording:
    """Everything compass-render-scene writes, before it is written."""

    plan: Plan
    layout: SceneLayout
    intrinsics: Intrinsics
    camera_to_table: np.ndarray
    view: RenderedView
    intents: list[SceneIntent] = field(default_factory=list)


def part_colour(category: str, part: str) -> np.ndarray:
    """A stable colour (3,) for a category's part (same part name, same colour across instances)."""
    digest = hashlib.sha1(f"{category}/{part}".encode()).digest()
    return _PALETTE[digest[0] % len(_PALETTE)]


def scene_extent(layout: SceneLayout) -> float:
    """Radius (m) around the objects' centre that holds every footprint."""
    centre = layout.xy.mean(axis=0)
    return float((np.linalg.norm(layout.xy - centre, axis=1) + layout.radii).max())


def choose_plan(seed: int, index: int | None = None, search: int = 2000, max_extent: float = 0.35,
                min_objects: int = 3, split: str | None = "test_seen") -> Plan:
    """A tabletop composition whose confusing pair is told apart by action intents.

    It spans at most max_extent metres, holds at least min_objects objects and, by default, belongs to the
    benchmark's test_seen split: a composition no model was trained on, with intents phrased by the seen
    grammar (test_unseen phrasings are the benchmark's harder generalisation test). split None: any.
    """
    plans = make_plans(search, seed)
    if index is not None:
        return plans[index]
    for plan in plans:
        pair = PAIRS_BY_NAME[plan.pair]
        cats = (CATEGORIES[pair.a], CATEGORIES[pair.b])
        if split is not None and plan.split != split:
            continue
        if all(c.scene == "table" for c in cats) and pair.affordance not in ("grasp", "wrapgrasp"):
            layout = compose_scene(plan)
            if (layout.scene_scale == "table" and scene_extent(layout) <= max_extent
                    and len(layout.categories) >= min_objects):
                return plan
    raise ValueError(f"no tabletop {split or ''} composition within {max_extent} m among the first {search} of "
                     f"seed {seed}")


def camera_pose(layout: SceneLayout, rng: np.random.Generator, intr: Intrinsics, zoom_out: float = 1.0) -> np.ndarray:
    """(4,4) camera-to-table pose above the table, looking at the objects (`zoom_out` scales the distance)."""
    heights = np.array([max(float(m.v[:, 2].max()) for m in parts) for parts in layout.world])
    target = np.r_[layout.xy.mean(axis=0), float(np.median(heights)) * 0.3]
    extent = scene_extent(layout)
    half_fov = np.arctan(intr.height / 2 / intr.fy)
    elev = np.radians(rng.uniform(55, 70))
    azim = rng.uniform(0, 2 * np.pi)
    dist = max(0.45, extent / np.tan(half_fov) * rng.uniform(1.1, 1.2)) * zoom_out
    eye = target + dist * np.array([np.cos(elev) * np.cos(azim), np.cos(elev) * np.sin(azim), np.sin(elev)])
    return look_at(eye, target)


def raycast(meshes: list[Mesh], cam: np.ndarray, intr: Intrinsics):
    """Ray-cast `meshes` from camera pose `cam` (camera-to-world, OpenCV axes) at `intr`'s resolution.

    Returns (hit (H,W) bool, depth (H,W) float32 z in the camera frame (0 where no hit), geometry id
    (H,W) int64 (index into `meshes`), triangle id (H,W) int64, triangle normals (H,W,3) world frame).
    """
    scene = o3d.t.geometry.RaycastingScene()
    for m in meshes:
        scene.add_triangles(o3d.core.Tensor(m.v.astype(np.float32)), o3d.core.Tensor(m.f.astype(np.uint32)))
    # open3d casts through pixel centres (u + 0.5, v + 0.5); the OpenCV convention puts them at (u, v).
    k = np.array([[intr.fx, 0, intr.cx + 0.5], [0, intr.fy, intr.cy + 0.5], [0, 0, 1]])
    rays = scene.create_rays_pinhole(o3d.core.Tensor(k), o3d.core.Tensor(np.linalg.inv(cam)),
                                     intr.width, intr.height)
    hit = scene.cast_rays(rays)
    t = hit["t_hit"].numpy()
    ok = np.isfinite(t)
    r = rays.numpy()
    pts = r[..., :3] + np.where(ok, t, 0.0)[..., None] * r[..., 3:]
    depth = np.where(ok, (pts - cam[:3, 3]) @ cam[:3, 2], 0.0).astype(np.float32)
    return (ok, depth, hit["geometry_ids"].numpy().astype(np.int64), hit["primitive_ids"].numpy().astype(np.int64),
            hit["primitive_normals"].numpy())


def shade(albedo: np.ndarray, normals: np.ndarray, hit: np.ndarray, cam: np.ndarray,
          rng: np.random.Generator) -> np.ndarray:
    """RGB (H,W,3) uint8: albedo (H,W,3) lit from near the camera (two-sided Lambert), 2-level noise, grey sky."""
    light = -cam[:3, 2] + np.array([0.2, 0.1, 1.0])
    light /= np.linalg.norm(light)
    lambert = np.abs(normals @ light)  # two-sided: thin parts are lit from either side
    rgb = albedo * (0.35 + 0.65 * lambert)[..., None] + rng.normal(0, 2.0, albedo.shape)
    rgb[~hit] = [235, 235, 240]
    return rgb.clip(0, 255).astype(np.uint8)


def render_view(layout: SceneLayout, cam: np.ndarray, intr: Intrinsics, table_half: float | None = None,
                depth_noise: float = 0.0, rng: np.random.Generator | None = None) -> RenderedView:
    """Ray-cast the objects and a table under camera pose `cam` (camera-to-table, OpenCV axes)."""
    rng = rng or np.random.default_rng(0)
    meshes = [Mesh.concat(parts) for parts in layout.world]
    part_of_tri = [np.concatenate([np.full(len(p.f), j) for j, p in enumerate(parts)]) for parts in layout.world]
    half = table_half or float(np.abs(layout.xy).max() + layout.radii.max() + 0.25)
    table = box(2 * half, 2 * half, 0.03, c=(float(layout.xy[:, 0].mean()), float(layout.xy[:, 1].mean()), -0.015))
    ok, depth, gid, pid, normals = raycast([*meshes, table], cam, intr)
    n_obj = len(meshes)
    instance = np.full(depth.shape, -2, np.int16)
    instance[ok & (gid == n_obj)] = -1
    albedo = np.zeros((*depth.shape, 3))
    albedo[ok & (gid == n_obj)] = TABLE_COLOUR
    for kk, parts in enumerate(layout.world):
        sel = ok & (gid == kk)
        instance[sel] = kk
        names = list(CATEGORIES[layout.categories[kk]].parts)
        lut = np.array([part_colour(layout.categories[kk], names[j]) for j in range(len(parts))])
        albedo[sel] = lut[part_of_tri[kk][pid[sel]]]
    rgb = shade(albedo, normals, ok, cam, rng)
    depth = depth + (rng.normal(0, depth_noise, depth.shape) if depth_noise > 0 else 0)
    depth[~ok] = np.nan
    return RenderedView(rgb, depth.astype(np.float32), instance)


def scene_intents(plan: Plan, layout: SceneLayout) -> list[SceneIntent]:
    """Two action intents that select the two pair members, then one intent nothing in view affords."""
    rng = np.random.default_rng([plan.seed, plan.index, 2])
    pair = PAIRS_BY_NAME[plan.pair]
    specs = QuerySampler().sample(rng, pair, layout.categories, SPLIT_PARTITION[plan.split], 2, 0, 0, 2, 6)
    chosen = []
    for member in (pair.a, pair.b):
        spec = next(q for q in specs if q.target_category == member and q.style == "action")
        chosen.append(spec)
    chosen.append(next(q for q in specs if q.kind == "negative"))
    return [SceneIntent(q.text, q.kind, q.target_instance, q.target_category, q.affordance) for q in chosen]


def build_recording(seed: int, index: int | None = None, intents: list[str] | None = None,
                    intr: Intrinsics = DEFAULT_INTRINSICS, depth_noise: float = 0.001) -> SceneRecording:
    """Compose, place the camera, render and choose the intents of one recording (deterministic in seed)."""
    plan = choose_plan(seed, index)
    layout = compose_scene(plan)
    zoom_out = 1.0
    for _ in range(8):  # back off until no object touches the image border
        rng = np.random.default_rng([seed, 4242])
        cam = camera_pose(layout, rng, intr, zoom_out)
        view = render_view(layout, cam, intr, depth_noise=depth_noise, rng=rng)
        border = np.concatenate([view.instance[0], view.instance[-1], view.instance[:, 0], view.instance[:, -1]])
        if not (border >= 0).any():
            break
        zoom_out *= 1.15
    chosen = ([SceneIntent(t, "given", -2, None, "unknown") for t in intents] if intents
              else scene_intents(plan, layout))
    return SceneRecording(plan, layout, intr, cam, view, chosen)


def _messages(store, rec: SceneRecording, stamp_ns: int, noise_rng: np.random.Generator, depth_noise: float):
    """Rosbags message objects (image, info, depth) of one frame with its own depth noise."""
    sec, nsec = divmod(stamp_ns, 10**9)
    t = store.types
    header = t["std_msgs/msg/Header"](stamp=t["builtin_interfaces/msg/Time"](sec=sec, nanosec=nsec),
                                      frame_id=FRAME_ID)
    intr = rec.intrinsics
    h, w = intr.height, intr.width
    image = t["sensor_msgs/msg/Image"](header=header, height=h, width=w, encoding="rgb8", is_bigendian=0,
                                       step=w * 3, data=rec.view.rgb.reshape(-1))
    depth = rec.view.depth_m + (noise_rng.normal(0, depth_noise, rec.view.depth_m.shape) if depth_noise else 0)
    mm = np.where(np.isfinite(depth), np.round(depth * 1000.0), 0).clip(0, 65535).astype("<u2")
    depth_msg = t["sensor_msgs/msg/Image"](header=header, height=h, width=w, encoding="16UC1", is_bigendian=0,
                                           step=w * 2, data=mm.view(np.uint8).reshape(-1))
    roi = t["sensor_msgs/msg/RegionOfInterest"](x_offset=0, y_offset=0, height=0, width=0, do_rectify=False)
    info = t["sensor_msgs/msg/CameraInfo"](
        header=header, height=h, width=w, distortion_model="plumb_bob", d=np.zeros(5),
        k=np.array([intr.fx, 0, intr.cx, 0, intr.fy, intr.cy, 0, 0, 1], float),
        r=np.eye(3).reshape(-1), p=np.array([intr.fx, 0, intr.cx, 0, 0, intr.fy, intr.cy, 0, 0, 0, 1, 0], float),
        binning_x=0, binning_y=0, roi=roi)
    return image, info, depth_msg


def write_recording(rec: SceneRecording, out: Path, frames_per_intent: int = 6, rate_hz: float = 5.0,
                    depth_noise: float = 0.001, seed: int = 0, start_stamp_ns: int = BASE_STAMP_NS) -> dict:
    """Write the bag and the ground-truth sidecar; returns the ground-truth document."""
    writer = BagWriter(out)
    store = writer.store
    sensor = make_qos(reliable=False, depth=5)
    writer.add_topic(topics.COLOR_IMAGE, "sensor_msgs/msg/Image", sensor)
    writer.add_topic(topics.CAMERA_INFO, "sensor_msgs/msg/CameraInfo", sensor)
    writer.add_topic(topics.DEPTH_IMAGE, "sensor_msgs/msg/Image", sensor)
    writer.add_topic(topics.INTENT, "std_msgs/msg/String", make_qos(transient_local=True, depth=1))
    noise_rng = np.random.default_rng([seed, 99])
    period_ns = int(1e9 / rate_hz)
    stamp = start_stamp_ns
    frames = []
    for intent in rec.intents:
        intent.start_s = (stamp - start_stamp_ns) / 1e9
        writer.write(topics.INTENT, stamp, store.types["std_msgs/msg/String"](data=intent.text))
        for _ in range(frames_per_intent):
            stamp += period_ns
            image, info, depth = _messages(store, rec, stamp, noise_rng, depth_noise)
            writer.write(topics.COLOR_IMAGE, stamp, image)
            writer.write(topics.CAMERA_INFO, stamp, info)
            writer.write(topics.DEPTH_IMAGE, stamp, depth)
            frames.append(stamp)
    writer.close()

    table_to_cam = np.linalg.inv(rec.camera_to_table)
    view = rec.view
    objects, clouds = [], {}
    surface_rng = np.random.default_rng([seed, 11])
    for k, cat in enumerate(rec.layout.categories):
        v, u = np.nonzero(view.instance == k)
        clouds[f"object_{k}"] = backproject_pixels(view.depth_m, rec.intrinsics, v, u)
        # the whole surface, hidden faces included (a grasp on completed far faces is checked against it)
        surf, _ = sample_surface(rec.layout.world[k], 4096, surface_rng)
        clouds[f"surface_{k}"] = (surf @ table_to_cam[:3, :3].T + table_to_cam[:3, 3]).astype(np.float32)
        objects.append({
            "instance": k, "category": cat, "role": rec.layout.roles[k], "parts": list(CATEGORIES[cat].parts),
            "pose_in_camera": (table_to_cam @ rec.layout.poses[k]).round(6).tolist(),
            "visible_pixels": int(len(u)),
            "bbox": [int(u.min()), int(v.min()), int(u.max()) + 1, int(v.max()) + 1] if len(u) else None,
        })
    doc = {
        "composition": {"seed": rec.plan.seed, "index": rec.plan.index, "pair": rec.plan.pair,
                        "split": rec.plan.split, "affordance": PAIRS_BY_NAME[rec.plan.pair].affordance},
        "frame_id": FRAME_ID,
        "intrinsics": {"fx": rec.intrinsics.fx, "fy": rec.intrinsics.fy, "cx": rec.intrinsics.cx,
                       "cy": rec.intrinsics.cy, "width": rec.intrinsics.width, "height": rec.intrinsics.height},
        "camera_to_table": rec.camera_to_table.round(6).tolist(),
        "objects": objects,
        "intents": [vars(i) for i in rec.intents],
        "frames": len(frames), "rate_hz": rate_hz, "first_stamp_ns": frames[0], "last_stamp_ns": frames[-1],
    }
    (out / "ground_truth.json").write_text(json.dumps(doc, indent=2))
    np.savez_compressed(out / "ground_truth.npz", instance_mask=view.instance, rgb=view.rgb, depth_m=view.depth_m,
                        **clouds)
    return doc


def build_parser() -> argparse.ArgumentParser:
    """Argument parser of compass-render-scene."""
    p = argparse.ArgumentParser(prog="compass-render-scene", description=__doc__.split("\n")[0])
    p.add_argument("--out", type=Path, required=True, help="new bag folder to write")
    p.add_argument("--seed", type=int, default=0, help="benchmark seed: picks the composition and the camera")
    p.add_argument("--index", type=int, help="composition index in the seed's plan (default: first table scene)")
    p.add_argument("--intent", action="append", dest="intents", metavar="TEXT",
                   help="intent to record (repeatable); default: two that pick different objects + one to abstain")
    p.add_argument("--frames-per-intent", type=int, default=6, help="frames after each intent (default 6)")
    p.add_argument("--rate", type=float, default=5.0, help="frame rate in Hz (default 5)")
    p.add_argument("--depth-noise", type=float, default=0.001, help="depth noise std in metres (default 0.001)")
    p.add_argument("--start-stamp", type=float, default=BASE_STAMP_NS / 1e9,
                   help="header stamp of the first message, seconds (default 1.7e9); recordings with other "
                        "start stamps can be told apart downstream")
    p.add_argument("--json", action="store_true", help="print the ground truth as JSON")
    return p


def main(argv: list[str] | None = None) -> int:
    """Entry point of compass-render-scene."""
    args = build_parser().parse_args(sys.argv[1:] if argv is None else argv)
    if args.out.exists():
        raise SystemExit(f"compass-render-scene: {args.out} exists; choose a new folder")
    if args.frames_per_intent < 1 or args.rate <= 0:
        raise SystemExit("compass-render-scene: --frames-per-intent must be >= 1 and --rate > 0")
    if args.intents and any(not t.strip() for t in args.intents):
        raise SystemExit("compass-render-scene: --intent must not be empty")
    rec = build_recording(args.seed, args.index, args.intents, depth_noise=args.depth_noise)
    doc = write_recording(rec, args.out, args.frames_per_intent, args.rate, args.depth_noise, args.seed,
                          int(round(args.start_stamp * 1e9)))
    if args.json:
        print(json.dumps(doc, indent=2))
    else:
        cats = ", ".join(o["category"] for o in doc["objects"])
        print(f"wrote {args.out}: {doc['frames']} frames of {cats} ({doc['composition']['pair']})")
        for i in doc["intents"]:
            target = doc["objects"][i["target_instance"]]["category"] if i["target_instance"] >= 0 else "none"
            print(f"  intent {i['text']!r} -> {target}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
