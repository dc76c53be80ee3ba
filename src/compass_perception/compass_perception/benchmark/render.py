"""Partial views: ray-cast a composition from a random camera above the table (open3d RaycastingScene).

Every hit keeps the instance (geometry id) and part (triangle id -> part) it came from, so partial
clouds carry exact labels, like the full-surface samples.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import open3d as o3d

from compass_perception.benchmark.meshes import Mesh

IMAGE_WIDTH = 640
IMAGE_HEIGHT = 480
FOV_DEG = 60.0  # vertical field of view


@dataclass
class PartialView:
    """Ray-cast view: points (M,3) table frame, instance (M,), part (M,), camera-to-table (4,4), fx fy cx cy.

    `pixel` (M,) is each point's flat pixel index (row * IMAGE_WIDTH + column) in the rendered image.
    """

    points: np.ndarray
    instance: np.ndarray
    part: np.ndarray
    camera: np.ndarray
    intrinsics: np.ndarray
    pixel: np.ndarray


def look_at(eye: np.ndarray, target: np.ndarray) -> np.ndarray:
    """(4,4) camera-to-world pose, OpenCV axes (x right, y down, z forward), world z up."""
    z = target - eye
    z /= np.linalg.norm(z)
    x = np.cross(z, [0.0, 0.0, 1.0])
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    t = np.eye(4)
    t[:3, 0], t[:3, 1], t[:3, 2], t[:3, 3] = x, y, z, eye
    return t


def render_partial(
    instances: list[list[Mesh]], rng: np.random.Generator, centres: np.ndarray, radii: np.ndarray,
    heights: np.ndarray, min_points: int = 64, tries: int = 5,
) -> PartialView:
    """Ray-cast `instances` (each a list of world-frame part meshes) from a random elevated camera.

    `centres` (K,2), `radii` (K,) and `heights` (K,) describe the footprints, to aim the camera. A camera
    that sees fewer than `min_points` points of some instance is re-drawn (up to `tries` times; the last
    draw with the most points on its least visible instance is kept).
    """
    scene = o3d.t.geometry.RaycastingScene()
    part_of_tri = []
    for parts in instances:
        m = Mesh.concat(parts)
        scene.add_triangles(o3d.core.Tensor(m.v.astype(np.float32)), o3d.core.Tensor(m.f.astype(np.uint32)))
        part_of_tri.append(np.concatenate([np.full(len(p.f), k) for k, p in enumerate(parts)]))
    target = np.r_[centres.mean(axis=0), float(np.median(heights)) * 0.4]
    extent = float((np.linalg.norm(centres - target[:2], axis=1) + radii).max())
    extent = max(extent, float(heights.max()) * 0.6)
    fy = IMAGE_HEIGHT / 2 / np.tan(np.radians(FOV_DEG) / 2)
    intr = np.array([fy, fy, IMAGE_WIDTH / 2, IMAGE_HEIGHT / 2])
    best = None
    for _ in range(tries):
        elev = np.radians(rng.uniform(30, 70))
        azim = rng.uniform(0, 2 * np.pi)
        dist = extent / np.tan(np.radians(FOV_DEG) / 2) * rng.uniform(1.0, 1.2)
        eye = target + dist * np.array([np.cos(elev) * np.cos(azim), np.cos(elev) * np.sin(azim), np.sin(elev)])
        cam = look_at(eye, target)
        k = np.array([[intr[0], 0, intr[2]], [0, intr[1], intr[3]], [0, 0, 1]])
        rays = scene.create_rays_pinhole(o3d.core.Tensor(k), o3d.core.Tensor(np.linalg.inv(cam)),
                                         IMAGE_WIDTH, IMAGE_HEIGHT)
        hit = scene.cast_rays(rays)
        t = hit["t_hit"].numpy().reshape(-1)
        ok = np.isfinite(t)
        r = rays.numpy().reshape(-1, 6)[ok]
        pts = r[:, :3] + t[ok, None] * r[:, 3:]
        gid = hit["geometry_ids"].numpy().reshape(-1)[ok].astype(np.int64)
        pid = hit["primitive_ids"].numpy().reshape(-1)[ok].astype(np.int64)
        part = np.zeros(len(gid), np.int64)
        for k, lut in enumerate(part_of_tri):
            sel = gid == k
            part[sel] = lut[pid[sel]]
        counts = np.bincount(gid, minlength=len(instances))
        if best is None or counts.min() > best[0]:
            best = (counts.min(), PartialView(pts, gid, part, cam, intr, np.flatnonzero(ok)))
        if counts.min() >= min_points:
            break
    return best[1]
