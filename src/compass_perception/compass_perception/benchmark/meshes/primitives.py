"""Procedural triangle meshes: the Mesh type and its primitives (box, lathe, tube, extrusion, ellipsoid).

Meshes are plain numpy arrays (vertices (V,3) float64 metres, triangles (F,3) int32) so that building
thousands of instances is cheap; open3d is used on them for ray casting and distances (render.py,
sampling.py).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np


@dataclass
class Mesh:
    """A triangle mesh: `v` (V,3) float64 vertices, `f` (F,3) int32 triangles."""

    v: np.ndarray
    f: np.ndarray

    def transformed(self, rot: np.ndarray | None = None, t=(0.0, 0.0, 0.0)) -> Mesh:
        """Mesh with vertices rot @ v + t (rot (3,3))."""
        v = self.v if rot is None else self.v @ np.asarray(rot).T
        return Mesh(v + np.asarray(t, dtype=np.float64), self.f)

    def scaled(self, s) -> Mesh:
        """Mesh with vertices multiplied by `s` (scalar or (3,))."""
        return Mesh(self.v * np.asarray(s, dtype=np.float64), self.f)

    @staticmethod
    def concat(meshes: list[Mesh]) -> Mesh:
        """One mesh holding all `meshes`."""
        vs, fs, off = [], [], 0
        for m in meshes:
            vs.append(m.v)
            fs.append(m.f + off)
            off += len(m.v)
        return Mesh(np.concatenate(vs), np.concatenate(fs).astype(np.int32))

    def areas(self) -> np.ndarray:
        """(F,) triangle areas."""
        a, b, c = self.v[self.f[:, 0]], self.v[self.f[:, 1]], self.v[self.f[:, 2]]
        return 0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1)

    def split(self, mask_fn: Callable[[np.ndarray], np.ndarray]) -> tuple[Mesh, Mesh]:
        """(triangles whose centroid satisfies mask_fn, the rest), both with the full vertex array."""
        cen = self.v[self.f].mean(axis=1)
        m = mask_fn(cen)
        return Mesh(self.v, self.f[m]), Mesh(self.v, self.f[~m])


def subdivide(mesh: Mesh, max_edge: float, max_levels: int = 5) -> Mesh:
    """`mesh` with every triangle split in four (edge midpoints shared) until no edge exceeds `max_edge`.

    Uniform splitting keeps the mesh free of T-junctions, so a smooth deformation of its vertices
    afterwards (generate.bend_flat) bends long, flat parts such as a box handle without cracks.
    """
    v, f = mesh.v, mesh.f.astype(np.int64)
    for _ in range(max_levels):
        edges = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
        if len(f) == 0 or np.linalg.norm(v[edges[:, 0]] - v[edges[:, 1]], axis=1).max() <= max_edge:
            break
        key = np.sort(edges, axis=1)
        uniq, inv = np.unique(key, axis=0, return_inverse=True)
        mid = len(v) + inv.reshape(3, -1).T  # (F, 3): midpoints of edges 01, 12, 20
        v = np.concatenate([v, (v[uniq[:, 0]] + v[uniq[:, 1]]) / 2])
        a, b, c = f.T
        ab, bc, ca = mid.T
        f = np.concatenate([np.stack(t, 1) for t in ((a, ab, ca), (ab, b, bc), (ca, bc, c), (ab, bc, ca))])
    return Mesh(v, f.astype(np.int32))


def rot_x(a: float) -> np.ndarray:
    """Rotation matrix about x by `a` radians."""
    c, s = np.cos(a), np.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def rot_y(a: float) -> np.ndarray:
    """Rotation matrix about y by `a` radians."""
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def rot_z(a: float) -> np.ndarray:
    """Rotation matrix about z by `a` radians."""
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


_AXIS = {"z": np.eye(3), "x": rot_y(np.pi / 2), "y": rot_x(-np.pi / 2)}


def box(sx: float, sy: float, sz: float, c=(0.0, 0.0, 0.0)) -> Mesh:
    """Axis-aligned box of size (sx, sy, sz) centred at c."""
    v = np.array([[x, y, z] for x in (-0.5, 0.5) for y in (-0.5, 0.5) for z in (-0.5, 0.5)])
    v = v * [sx, sy, sz] + np.asarray(c)
    f = np.array([[0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1],
                  [2, 3, 7], [2, 7, 6], [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3]], dtype=np.int32)
    return Mesh(v, f)


def lathe(profile, n: int = 24, c=(0.0, 0.0, 0.0), axis: str = "z") -> Mesh:
    """Surface of revolution of `profile` [(r, h), ...] (bottom to top) about `axis`, base at c."""
    prof = np.asarray(profile, dtype=np.float64)
    ang = np.linspace(0.0, 2 * np.pi, n, endpoint=False)
    ca, sa = np.cos(ang), np.sin(ang)
    v = np.stack([prof[:, :1] * ca, prof[:, :1] * sa, np.repeat(prof[:, 1:2], n, axis=1)], axis=-1)
    v = v.reshape(-1, 3)
    i = np.arange(len(prof) - 1)[:, None] * n
    j = np.arange(n)[None, :]
    a, b = i + j, i + (j + 1) % n
    f = np.stack([np.stack([a, b, b + n], -1), np.stack([a, b + n, a + n], -1)], axis=2).reshape(-1, 3)
    return Mesh(v @ _AXIS[axis].T + np.asarray(c), f.astype(np.int32))


def cylinder(r: float, h: float, c=(0.0, 0.0, 0.0), axis: str = "z", n: int = 20, r_top=None) -> Mesh:
    """Closed (optionally tapered) cylinder of height h along `axis`, centred at c."""
    rt = r if r_top is None else r_top
    m = lathe([(0, -h / 2), (r, -h / 2), (rt, h / 2), (0, h / 2)], n=n, axis=axis)
    return m.transformed(t=c)


def ellipsoid(rx: float, ry: float, rz: float, c=(0.0, 0.0, 0.0), n: int = 16, z_min: float = -1.0) -> Mesh:
    """Ellipsoid with radii (rx, ry, rz) at c; z_min in [-1, 1] cuts it (0 = upper half dome, closed)."""
    t = np.linspace(np.arcsin(z_min), np.pi / 2, max(4, n // 2))
    prof = [(np.cos(x), np.sin(x)) for x in t]
    if z_min > -1.0:
        prof = [(0.0, z_min)] + prof
    return lathe(prof, n=n).scaled((rx, ry, rz)).transformed(t=c)


def _frames(path: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    tan = np.gradient(path, axis=0)
    tan /= np.linalg.norm(tan, axis=1, keepdims=True) + 1e-12
    ref = np.where(np.abs(tan[:, 2:3]) < 0.9, [[0.0, 0.0, 1.0]], [[1.0, 0.0, 0.0]])
    n1 = np.cross(tan, ref)
    n1 /= np.linalg.norm(n1, axis=1, keepdims=True) + 1e-12
    return n1, np.cross(tan, n1)


def tube(path, r: float, n: int = 8, closed: bool = False) -> Mesh:
    """Tube of radius r swept along `path` (M,3); `closed` joins the ends (rings)."""
    path = np.asarray(path, dtype=np.float64)
    n1, n2 = _frames(path)
    ang = np.linspace(0.0, 2 * np.pi, n, endpoint=False)
    v = path[:, None, :] + r * (np.cos(ang)[None, :, None] * n1[:, None] + np.sin(ang)[None, :, None] * n2[:, None])
    m = len(path)
    rows = m if closed else m - 1
    i = np.arange(rows)[:, None] * n
    j = np.arange(n)[None, :]
    a, b = i + j, i + (j + 1) % n
    a2, b2 = (a + n) % (m * n), (b + n) % (m * n)
    f = np.stack([np.stack([a, b, b2], -1), np.stack([a, b2, a2], -1)], axis=2).reshape(-1, 3)
    return Mesh(v.reshape(-1, 3), f.astype(np.int32))


def arc(center, radius: float, a0: float, a1: float, plane: str = "xz", m: int = 12) -> np.ndarray:
    """(m,3) points on a circular arc from angle a0 to a1 in `plane` ("xz", "xy" or "yz")."""
    t = np.linspace(a0, a1, m)
    c = np.asarray(center, dtype=np.float64)
    u, w = radius * np.cos(t), radius * np.sin(t)
    z = np.zeros_like(t)
    pts = {"xz": (u, z, w), "xy": (u, w, z), "yz": (z, u, w)}[plane]
    return np.stack(pts, axis=1) + c


def ring(center, radius: float, r: float, plane: str = "xy", m: int = 16, n: int = 8) -> Mesh:
    """Torus of major radius `radius`, tube radius r, in `plane`."""
    return tube(arc(center, radius, 0, 2 * np.pi * (1 - 1 / m), plane, m), r, n, closed=True)


def extrude(poly, z0: float, z1: float) -> Mesh:
    """Prism of the convex polygon `poly` (P,2) (counter-clockwise, xy) between heights z0 and z1."""
    p = np.asarray(poly, dtype=np.float64)
    k = len(p)
    v = np.concatenate([np.c_[p, np.full(k, z0)], np.c_[p, np.full(k, z1)]])
    i = np.arange(k)
    j = (i + 1) % k
    sides = np.concatenate([np.stack([i, j, j + k], 1), np.stack([i, j + k, i + k], 1)])
    fan = np.stack([np.zeros(k - 2, int), np.arange(1, k - 1), np.arange(2, k)], 1)
    f = np.concatenate([sides, fan[:, ::-1], fan + k])
    return Mesh(v, f.astype(np.int32))


def rounded_rect(lx: float, ly: float, rad: float, m: int = 6) -> np.ndarray:
    """(P,2) counter-clockwise outline of a rectangle with rounded corners, centred at 0."""
    pts = []
    for cx, cy, a0 in ((lx / 2 - rad, ly / 2 - rad, 0.0), (-lx / 2 + rad, ly / 2 - rad, np.pi / 2),
                       (-lx / 2 + rad, -ly / 2 + rad, np.pi), (lx / 2 - rad, -ly / 2 + rad, 1.5 * np.pi)):
        for t in np.linspace(a0, a0 + np.pi / 2, m):
            pts.append((cx + rad * np.cos(t), cy + rad * np.sin(t)))
    return np.array(pts)


def ellipse(lx: float, ly: float, m: int = 24, power: float = 1.0) -> np.ndarray:
    """(m,2) counter-clockwise outline of an ellipse (power < 1 makes it boxier)."""
    t = np.linspace(0, 2 * np.pi, m, endpoint=False)
    c, s = np.cos(t), np.sin(t)
    return np.c_[lx / 2 * np.sign(c) * np.abs(c) ** power, ly / 2 * np.sign(s) * np.abs(s) ** power]


def wall_profile(outer, thickness: float) -> list[tuple[float, float]]:
    """Closed container profile: outer wall bottom-to-top, rim, inner wall top-to-bottom, inner floor."""
    outer = [(float(r), float(h)) for r, h in outer]
    inner = [(max(r - thickness, 0.0), max(h, thickness)) for r, h in outer[1:]][::-1]
    return [(0.0, 0.0), *outer, *inner, (0.0, thickness)]


#: An object's meshes by part name.
Parts = dict[str, Mesh]


def _u(rng: np.random.Generator, lo: float, hi: float) -> float:
    return float(rng.uniform(lo, hi))


def _handle_arc(x0: float, z0: float, z1: float, reach: float, r: float, sign: float = 1.0) -> Mesh:
    """A D-shaped handle in the xz plane from (x0, z0) to (x0, z1) bulging `reach` outwards."""
    zc, hz = (z0 + z1) / 2, (z1 - z0) / 2
    t = np.linspace(-np.pi / 2, np.pi / 2, 14)
    pts = np.stack([x0 + sign * reach * np.cos(t) - sign * 0.3 * r, np.zeros_like(t), zc + hz * np.sin(t)], 1)
    return tube(pts, r, 8)
