"""Surface sampling with exact part labels, soft ground truth from distances, and table-top placement.

Soft ground truth of a region R (the parts of one instance that carry an affordance) at a point x of
the same instance: g(x) = 1 on R, else exp(-d(x,R)^2 / (2 sigma^2)) for d <= 3 sigma and 0 beyond, with
d the exact point-to-mesh distance (open3d RaycastingScene.compute_distance) and
sigma = clip(SIGMA_REL * object diagonal, SIGMA_MIN, SIGMA_MAX). Points of other instances are 0.
"""

from __future__ import annotations

import numpy as np
import open3d as o3d

from compass_perception.benchmark.meshes import Mesh, rot_z

SIGMA_REL = 0.015
SIGMA_MIN = 0.002
SIGMA_MAX = 0.03
BAND = 3.0
MIN_POINTS_PER_PART = 16


def soft_sigma(diagonal: float) -> float:
    """Width (m) of the soft boundary band for an object of bounding-box `diagonal` (m)."""
    return float(np.clip(SIGMA_REL * diagonal, SIGMA_MIN, SIGMA_MAX))


def sample_surface(parts: list[Mesh], n: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Area-weighted surface samples of a part list.

    Returns points (n,3) float64 and part (n,) int64 (index into `parts`). Each part gets a share of
    `n` proportional to its area, but at least MIN_POINTS_PER_PART (so thin tips and small buttons are
    never empty); within a part triangles are picked proportionally to area.
    """
    areas = [m.areas() for m in parts]
    tot = np.array([a.sum() for a in areas])
    if n < MIN_POINTS_PER_PART * len(parts):
        raise ValueError(f"n={n} too small for {len(parts)} parts")
    share = np.maximum(MIN_POINTS_PER_PART, np.floor(n * tot / tot.sum()).astype(int))
    share[np.argmax(share)] += n - share.sum()
    pts, lab = [], []
    for k, (m, a, c) in enumerate(zip(parts, areas, share, strict=True)):
        tri = rng.choice(len(a), size=c, p=a / a.sum())
        u, v = rng.random(c), rng.random(c)
        flip = u + v > 1
        u[flip], v[flip] = 1 - u[flip], 1 - v[flip]
        t = m.v[m.f[tri]]
        pts.append(t[:, 0] + u[:, None] * (t[:, 1] - t[:, 0]) + v[:, None] * (t[:, 2] - t[:, 0]))
        lab.append(np.full(c, k))
    return np.concatenate(pts), np.concatenate(lab)


def mesh_distance(mesh: Mesh, points: np.ndarray) -> np.ndarray:
    """(N,) exact distance from `points` (N,3) to the surface of `mesh`."""
    if len(points) == 0:
        return np.zeros(0)
    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(o3d.core.Tensor(mesh.v.astype(np.float32)), o3d.core.Tensor(mesh.f.astype(np.uint32)))
    return scene.compute_distance(o3d.core.Tensor(points.astype(np.float32))).numpy()


def soft_labels(region: Mesh, points: np.ndarray, on_region: np.ndarray, sigma: float) -> np.ndarray:
    """(N,) soft GT of `points` (N,3) of one instance for `region`; `on_region` (N,) bool are exact hits."""
    g = np.zeros(len(points))
    # Only points within the band of the region's bounding box can be non-zero: skip the rest.
    used = region.v[np.unique(region.f)]
    lo, hi = used.min(axis=0) - BAND * sigma, used.max(axis=0) + BAND * sigma
    near = np.flatnonzero(((points >= lo) & (points <= hi)).all(axis=1) & ~on_region)
    if near.size:
        d = mesh_distance(region, points[near])
        g[near] = np.where(d <= BAND * sigma, np.exp(-(d**2) / (2 * sigma**2)), 0.0)
    g[on_region] = 1.0
    return g


def footprint_radius(parts: list[Mesh]) -> float:
    """Radius of the xy circle around the origin that holds every vertex."""
    v = np.concatenate([m.v for m in parts])
    return float(np.hypot(v[:, 0], v[:, 1]).max())


def place(radii: list[float], rng: np.random.Generator, gap: float) -> np.ndarray:
    """(K,2) xy positions of K footprints (circles of `radii`) with pairwise clearance >= gap."""
    r = np.asarray(radii)
    half = np.sqrt((np.pi * (r + gap) ** 2).sum() / np.pi) * 1.3 + r.max()
    for _ in range(100):
        pos = np.zeros((len(r), 2))
        ok = True
        for i in range(len(r)):
            for _ in range(200):
                p = rng.uniform(-half, half, size=2)
                if all(np.linalg.norm(p - pos[j]) >= r[i] + r[j] + gap for j in range(i)):
                    pos[i] = p
                    break
            else:
                ok = False
                break
        if ok:
            return pos - pos.mean(axis=0)
        half *= 1.15
    raise RuntimeError("could not place objects without overlap")


def pose_matrix(scale: float, yaw: float, xy) -> np.ndarray:
    """(4,4) object-to-table transform: uniform scale, rotation about z, translation in the plane."""
    t = np.eye(4)
    t[:3, :3] = rot_z(yaw) * scale
    t[:2, 3] = xy
    return t
