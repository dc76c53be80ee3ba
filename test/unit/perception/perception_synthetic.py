"""Synthetic RGB-D table scenes with known instances, rendered with open3d RaycastingScene (CPU).

Used by the perception tests and benchmarks/bench_perception.py. World frame: z up, table top at z = 0.
The camera looks down at the table; depth is the z coordinate in the camera optical frame (metres).
RaycastingScene casts rays through pixel centres (u + 0.5, v + 0.5) of the render matrix, so the
returned Intrinsics use cx - 0.5, cy - 0.5 (OpenCV convention, see compass_common.camera).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import open3d as o3d
from compass_common.camera import Intrinsics

PALETTE = np.array(
    [[150, 120, 90], [200, 40, 40], [40, 160, 60], [40, 80, 200], [220, 180, 30], [160, 60, 180],
     [30, 170, 170], [240, 120, 20]],
    dtype=np.uint8,
)


@dataclass
class SyntheticFrame:
    """A rendered frame: rgb (H, W, 3) uint8, depth (H, W) float32 m (NaN = no hit), instance (H, W) int."""

    rgb: np.ndarray
    depth: np.ndarray
    instance: np.ndarray  # -1 background, 0 table, k >= 1 object k
    intrinsics: Intrinsics
    n_objects: int
    world_to_camera: np.ndarray


def look_at(eye: np.ndarray, target: np.ndarray, up=(0.0, 0.0, 1.0)) -> np.ndarray:
    """4x4 world-to-camera transform of an optical frame (x right, y down, z forward) at eye."""
    forward = (target - eye) / np.linalg.norm(target - eye)
    right = np.cross(forward, up)
    right /= np.linalg.norm(right)
    down = np.cross(forward, right)
    rot = np.stack([right, down, forward])
    out = np.eye(4)
    out[:3, :3] = rot
    out[:3, 3] = -rot @ eye
    return out


def default_objects() -> list[o3d.geometry.TriangleMesh]:
    """Four objects of table-top size, apart by more than the clustering radius."""
    box = o3d.geometry.TriangleMesh.create_box(0.07, 0.09, 0.12).translate((-0.22, -0.05, 0.0))
    cyl = o3d.geometry.TriangleMesh.create_cylinder(0.04, 0.14, resolution=40).translate((-0.05, 0.10, 0.07))
    sph = o3d.geometry.TriangleMesh.create_sphere(0.05, resolution=30).translate((0.10, -0.05, 0.05))
    flat = o3d.geometry.TriangleMesh.create_box(0.10, 0.06, 0.08)
    flat.rotate(o3d.geometry.get_rotation_matrix_from_xyz((0, 0, 0.6)), center=(0, 0, 0))
    flat.translate((0.22, 0.12, 0.0))
    return [box, cyl, sph, flat]


def render_table_scene(
    width: int = 640,
    height: int = 480,
    fx: float | None = None,
    objects: list[o3d.geometry.TriangleMesh] | None = None,
    eye=(0.0, -0.55, 0.55),
    seed: int = 0,
    with_table: bool = True,
) -> SyntheticFrame:
    """Render a table (1.2 x 0.9 m) with objects; colour = instance colour shaded by the normal."""
    objects = default_objects() if objects is None else objects
    fx = fx if fx is not None else 0.9 * width
    k_render = np.array([[fx, 0, width / 2.0], [0, fx, height / 2.0], [0, 0, 1]])
    extrinsic = look_at(np.asarray(eye, float), np.array([0.0, 0.05, 0.0]))
    scene = o3d.t.geometry.RaycastingScene()
    ids = []
    if with_table:
        table = o3d.geometry.TriangleMesh.create_box(1.2, 0.9, 0.03).translate((-0.6, -0.45, -0.03))
        ids.append((scene.add_triangles(o3d.t.geometry.TriangleMesh.from_legacy(table)), 0))
    for k, mesh in enumerate(objects, start=1):
        ids.append((scene.add_triangles(o3d.t.geometry.TriangleMesh.from_legacy(mesh)), k))
    rays = scene.create_rays_pinhole(o3d.core.Tensor(k_render), o3d.core.Tensor(extrinsic), width, height)
    hit = scene.cast_rays(rays)
    t_hit = hit["t_hit"].numpy()
    geom = hit["geometry_ids"].numpy()
    normals = hit["primitive_normals"].numpy()
    rays_np = rays.numpy()
    world = rays_np[..., :3] + t_hit[..., None] * rays_np[..., 3:]
    with np.errstate(invalid="ignore"):
        cam = world @ extrinsic[:3, :3].T + extrinsic[:3, 3]
    finite = np.isfinite(t_hit)
    depth = np.where(finite, cam[..., 2], np.nan).astype(np.float32)
    instance = np.full((height, width), -1, dtype=np.int64)
    for geometry_id, k in ids:
        instance[finite & (geom == geometry_id)] = k
    rng = np.random.default_rng(seed)
    shade = np.clip(np.abs(normals[..., 2:3]) * 0.6 + 0.4, 0, 1)
    base = PALETTE[np.clip(instance, 0, None) % len(PALETTE)].astype(np.float32)
    rgb = np.where(instance[..., None] >= 0, base * shade, 30.0) + rng.normal(0, 4, (height, width, 3))
    intrinsics = Intrinsics(fx, fx, width / 2.0 - 0.5, height / 2.0 - 0.5, width, height)
    return SyntheticFrame(np.clip(rgb, 0, 255).astype(np.uint8), depth, instance, intrinsics,
                          len(objects), extrinsic)
