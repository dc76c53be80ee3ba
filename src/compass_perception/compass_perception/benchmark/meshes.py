"""Procedural triangle meshes: primitives (box, lathe, tube, extrusion, ellipsoid) and part-labelled objects.

Meshes are plain numpy arrays (vertices (V,3) float64 metres, triangles (F,3) int32) so that building
thousands of instances is cheap; open3d is used on them for ray casting and distances (render.py,
sampling.py). Each object builder returns its parts in its resting pose on the z=0 plane, z up, with
metric sizes drawn per instance from realistic ranges.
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


# ---------------------------------------------------------------------------------------------- objects
Parts = dict[str, Mesh]


def _u(rng: np.random.Generator, lo: float, hi: float) -> float:
    return float(rng.uniform(lo, hi))


def _handle_arc(x0: float, z0: float, z1: float, reach: float, r: float, sign: float = 1.0) -> Mesh:
    """A D-shaped handle in the xz plane from (x0, z0) to (x0, z1) bulging `reach` outwards."""
    zc, hz = (z0 + z1) / 2, (z1 - z0) / 2
    t = np.linspace(-np.pi / 2, np.pi / 2, 14)
    pts = np.stack([x0 + sign * reach * np.cos(t) - sign * 0.3 * r, np.zeros_like(t), zc + hz * np.sin(t)], 1)
    return tube(pts, r, 8)


def mug(rng) -> Parts:
    """A random mug: parts body, handle."""
    rad, h = _u(rng, 0.035, 0.05), _u(rng, 0.08, 0.12)
    flare = _u(rng, 1.0, 1.12)
    body = lathe(wall_profile([(rad, 0), (rad * (1 + flare) / 2, h / 2), (rad * flare, h)], 0.004))
    handle = _handle_arc(rad * (1 + flare) / 2, h * 0.2, h * 0.85, _u(rng, 0.025, 0.04), _u(rng, 0.005, 0.008))
    return {"body": body, "handle": handle}


def cup(rng) -> Parts:
    """A random cup: parts body."""
    rb, h = _u(rng, 0.022, 0.035), _u(rng, 0.08, 0.14)
    rt = rb * _u(rng, 1.15, 1.55)
    return {"body": lathe(wall_profile([(rb, 0), (rt, h)], 0.002))}


def bowl(rng) -> Parts:
    """A random bowl: parts body."""
    rad, h = _u(rng, 0.06, 0.11), _u(rng, 0.04, 0.08)
    base = _u(rng, 0.35, 0.55)
    s = np.linspace(0, 1, 8)
    outer = [(rad * (base + (1 - base) * np.sin(x * np.pi / 2)), h * (1 - np.cos(x * np.pi / 2)) ** 0.8)
             for x in s]
    return {"body": lathe(wall_profile(outer, 0.004), n=28)}


def spoon(rng) -> Parts:
    """A random spoon: parts head, handle."""
    lh, hw = _u(rng, 0.09, 0.13), _u(rng, 0.008, 0.013)
    hr, hl = _u(rng, 0.014, 0.022), _u(rng, 0.035, 0.05)
    handle = box(lh, hw, 0.003, (lh / 2, 0, 0.0015))
    head = ellipsoid(hl / 2, hr, 0.008, (lh + hl / 2 - 0.004, 0, 0.008))
    return {"handle": handle, "head": head}


def bottle(rng) -> Parts:
    """A random bottle: parts body, neck, cap."""
    rad, hb = _u(rng, 0.03, 0.045), _u(rng, 0.13, 0.22)
    rn, sh, nl = _u(rng, 0.011, 0.016), _u(rng, 0.02, 0.05), _u(rng, 0.025, 0.05)
    body = lathe([(0, 0), (rad, 0), (rad, hb), (rad * 0.7, hb + sh * 0.6), (rn, hb + sh)])
    neck = lathe([(rn, hb + sh), (rn, hb + sh + nl)])
    hc = _u(rng, 0.012, 0.02)
    cap = cylinder(rn * 1.15, hc, (0, 0, hb + sh + nl + hc / 2))
    return {"body": body, "neck": neck, "cap": cap}


def knife(rng) -> Parts:
    """A random knife: parts blade, point, handle."""
    lh, lb, wb = _u(rng, 0.09, 0.13), _u(rng, 0.10, 0.22), _u(rng, 0.018, 0.045)
    th = _u(rng, 0.012, 0.018)
    handle = box(lh, _u(rng, 0.016, 0.024), th, (lh / 2, 0, th / 2))
    z0, z1 = th / 2 - 0.001, th / 2 + 0.001
    xs = lh + 0.85 * lb
    blade = extrude([(lh, -wb / 2), (xs, -wb / 2), (xs, wb * 0.3), (lh, wb / 2)], z0, z1)
    point = extrude([(xs, -wb / 2), (lh + lb, -wb / 2 + wb * 0.1), (xs, wb * 0.3)], z0, z1)
    return {"handle": handle, "blade": blade, "point": point}


def fork(rng) -> Parts:
    """A random fork: parts tines, handle."""
    lh, hw = _u(rng, 0.11, 0.14), _u(rng, 0.010, 0.016)
    lt, sp = _u(rng, 0.03, 0.045), _u(rng, 0.020, 0.028)
    handle = Mesh.concat([box(lh, hw, 0.004, (lh / 2, 0, 0.002)),
                          box(0.012, sp, 0.004, (lh + 0.006, 0, 0.002))])
    tines = Mesh.concat([box(lt, 0.0028, 0.003, (lh + 0.012 + lt / 2, y, 0.002))
                         for y in np.linspace(-sp / 2 + 0.0014, sp / 2 - 0.0014, 4)])
    return {"handle": handle, "tines": tines}


def scissors(rng) -> Parts:
    """A random scissors: parts blades, rings."""
    lb, op = _u(rng, 0.07, 0.12), _u(rng, 0.05, 0.25)
    wb = _u(rng, 0.010, 0.016)
    blades = []
    for sgn, z in ((1, 0.003), (-1, 0.006)):
        b = extrude([(0, -wb / 2), (lb, -0.001), (lb, 0.001), (0, wb / 2)], z - 0.0012, z + 0.0012)
        blades.append(b.transformed(rot_z(sgn * op / 2)))
    rr, rt = _u(rng, 0.012, 0.02), _u(rng, 0.003, 0.0045)
    rings = []
    for sgn in (1, -1):
        c = np.array([-0.03 - rr, sgn * (rr + 0.002), 0.0045])
        rings.append(ring(c, rr, rt, "xy"))
        rings.append(tube(np.array([[0, 0, 0.0045], c + [rr, 0, 0]]), rt * 0.9, 6))
    return {"blades": Mesh.concat(blades), "rings": Mesh.concat(rings)}


def hammer(rng) -> Parts:
    """A random hammer: parts head, handle."""
    lh, rh = _u(rng, 0.25, 0.34), _u(rng, 0.011, 0.016)
    hl, hc = _u(rng, 0.09, 0.14), _u(rng, 0.022, 0.032)
    handle = cylinder(rh, lh, (lh / 2, 0, hc / 2), axis="x", n=12)
    head = Mesh.concat([box(hc, hl * 0.55, hc, (lh + hc / 2, -hl * 0.2, hc / 2)),
                        box(hc * 0.8, hl * 0.45, hc * 0.6, (lh + hc / 2, hl * 0.3, hc / 2))])
    return {"handle": handle, "head": head}


def screwdriver(rng) -> Parts:
    """A random screwdriver: parts tip, shaft, handle."""
    lh, rh = _u(rng, 0.08, 0.12), _u(rng, 0.011, 0.018)
    ls, rs = _u(rng, 0.06, 0.15), _u(rng, 0.0025, 0.004)
    handle = cylinder(rh, lh, (lh / 2, 0, rh), axis="x", n=10, r_top=rh * 0.85)
    shaft = cylinder(rs, ls - 0.015, (lh + (ls - 0.015) / 2, 0, rh), axis="x", n=8)
    tip = cylinder(rs, 0.015, (lh + ls - 0.0075, 0, rh), axis="x", n=8, r_top=rs * 0.35)
    return {"handle": handle, "shaft": shaft, "tip": tip}


def wrench(rng) -> Parts:
    """A random wrench: parts jaw, handle."""
    lh, wh, th = _u(rng, 0.14, 0.25), _u(rng, 0.014, 0.022), _u(rng, 0.005, 0.008)
    jw, jo = _u(rng, 0.03, 0.05), _u(rng, 0.012, 0.022)
    handle = box(lh, wh, th, (lh / 2, 0, th / 2))
    prong = (jw - jo) / 2
    jaw = Mesh.concat([box(0.012, jw, th, (lh + 0.006, 0, th / 2)),
                       box(0.022, prong, th, (lh + 0.023, jo / 2 + prong / 2, th / 2)),
                       box(0.022, prong, th, (lh + 0.023, -jo / 2 - prong / 2, th / 2))])
    return {"handle": handle, "jaw": jaw}


def pliers(rng) -> Parts:
    """A random pliers: parts jaws, handles."""
    lh, lj, op = _u(rng, 0.10, 0.15), _u(rng, 0.035, 0.06), _u(rng, 0.15, 0.35)
    th = 0.008
    handles = Mesh.concat([box(lh, 0.014, th, (-lh / 2, 0, th / 2)).transformed(rot_z(s * op / 2))
                           for s in (1, -1)])
    jaws = Mesh.concat([extrude([(0, -0.006), (lj, -0.002), (lj, 0.002), (0, 0.006)], 0, th)
                        .transformed(rot_z(s * 0.06)) for s in (1, -1)])
    return {"handles": handles, "jaws": jaws}


def _spouted_vessel(rng, rad, h, profile, spout_len, spout_r, handle_side=True, lid=True) -> Parts:
    body = lathe(profile, n=28)
    z0 = h * _u(rng, 0.25, 0.45)
    ang = _u(rng, 0.6, 1.0)
    p0 = np.array([rad * 0.9, 0, z0])
    p1 = p0 + spout_len * np.array([np.cos(ang), 0, np.sin(ang)])
    spout = tube(np.linspace(p0, p1, 6), spout_r, 8)
    parts = {"body": body, "spout": spout}
    if handle_side:
        parts["handle"] = _handle_arc(-rad * 0.95, h * 0.25, h * 0.85, _u(rng, 0.035, 0.05),
                                      _u(rng, 0.007, 0.011), sign=-1.0)
    if lid:
        top = profile[-1]
        lr = max(top[0], rad * 0.35)
        parts["lid"] = ellipsoid(lr, lr, _u(rng, 0.01, 0.025), (0, 0, top[1]), z_min=0.0)
    return parts


def kettle(rng) -> Parts:
    """A random kettle: parts body, spout, handle, lid."""
    rad, h = _u(rng, 0.07, 0.095), _u(rng, 0.15, 0.23)
    rt = rad * _u(rng, 0.6, 0.85)
    prof = [(0, 0), (rad, 0), (rad, h * 0.6), (rt, h)]
    return _spouted_vessel(rng, rad, h, prof, _u(rng, 0.04, 0.08), _u(rng, 0.008, 0.013))


def teapot(rng) -> Parts:
    """A random teapot: parts body, spout, handle, lid."""
    rad, h = _u(rng, 0.06, 0.085), _u(rng, 0.09, 0.13)
    prof = [(0, 0), (rad * 0.7, 0)] + [(rad * np.sin(t), h * (1 - np.cos(t)) / 1.7)
                                       for t in np.linspace(0.8, np.pi - 0.9, 6)]
    prof.append((prof[-1][0], prof[-1][1]))
    return _spouted_vessel(rng, rad, h, prof, _u(rng, 0.07, 0.11), _u(rng, 0.006, 0.01))


def pitcher(rng) -> Parts:
    """A random pitcher: parts body, spout, handle."""
    rad, h = _u(rng, 0.045, 0.07), _u(rng, 0.17, 0.26)
    prof = wall_profile([(rad, 0), (rad * 0.9, h * 0.6), (rad * 1.05, h)], 0.004)
    body = lathe(prof, n=28)
    lip = cylinder(0.02, _u(rng, 0.03, 0.05), (0, 0, 0), axis="x", n=10, r_top=0.006)
    lip = lip.transformed(rot_y(-0.3), (rad * 1.05 + 0.01, 0, h - 0.008))
    handle = _handle_arc(-rad * 0.95, h * 0.3, h * 0.9, _u(rng, 0.035, 0.05), _u(rng, 0.007, 0.011), -1.0)
    return {"body": body, "spout": lip, "handle": handle}


def pot(rng) -> Parts:
    """A random pot: parts body, handles, lid."""
    rad, h = _u(rng, 0.08, 0.13), _u(rng, 0.09, 0.16)
    body = lathe(wall_profile([(rad, 0), (rad, h)], 0.003), n=32)
    hr = _u(rng, 0.015, 0.025)
    handles = Mesh.concat([tube(arc((rad, 0, h * 0.8), hr, -np.pi / 2, np.pi / 2, "xz", 8) * [s, 1, 1], 0.005, 6)
                           for s in (1, -1)])
    lid = Mesh.concat([cylinder(rad * 1.02, 0.006, (0, 0, h + 0.003), n=32),
                       ellipsoid(0.015, 0.015, 0.015, (0, 0, h + 0.006), z_min=0.0)])
    return {"body": body, "handles": handles, "lid": lid}


def pan(rng) -> Parts:
    """A random pan: parts body, handle."""
    rad, h = _u(rng, 0.10, 0.15), _u(rng, 0.035, 0.06)
    body = lathe(wall_profile([(rad * 0.85, 0), (rad, h)], 0.003), n=32)
    lh = _u(rng, 0.16, 0.25)
    handle = box(lh, 0.025, 0.012, (0, 0, 0)).transformed(rot_y(-0.15), (rad + lh / 2 - 0.01, 0, h * 0.8))
    return {"body": body, "handle": handle}


def sponge(rng) -> Parts:
    """A random sponge: parts scrub, foam."""
    lx, ly = _u(rng, 0.08, 0.12), _u(rng, 0.05, 0.075)
    hf, hs = _u(rng, 0.02, 0.035), _u(rng, 0.004, 0.008)
    return {"foam": box(lx, ly, hf, (0, 0, hf / 2)), "scrub": box(lx, ly, hs, (0, 0, hf + hs / 2))}


def brush(rng) -> Parts:
    """A random brush: parts bristles, handle."""
    lh, rh = _u(rng, 0.12, 0.2), _u(rng, 0.008, 0.013)
    rb, lb = _u(rng, 0.018, 0.03), _u(rng, 0.025, 0.04)
    handle = cylinder(rh, lh, (lh / 2, 0, rb), axis="x", n=10)
    bristles = cylinder(rb, lb, (lh + lb / 2, 0, rb), axis="x", n=16)
    return {"handle": handle, "bristles": bristles}


def toothbrush(rng) -> Parts:
    """A random toothbrush: parts bristles, handle."""
    lh, wh = _u(rng, 0.14, 0.17), _u(rng, 0.009, 0.013)
    lb = _u(rng, 0.022, 0.03)
    handle = box(lh, wh, 0.007, (lh / 2, 0, 0.0035))
    bristles = box(lb, wh * 0.9, _u(rng, 0.009, 0.013), (lh - lb / 2 - 0.004, 0, 0.012))
    return {"handle": handle, "bristles": bristles}


def saw(rng) -> Parts:
    """A random saw: parts blade, handle."""
    lb, hb0, hb1 = _u(rng, 0.3, 0.5), _u(rng, 0.09, 0.13), _u(rng, 0.035, 0.06)
    blade = extrude([(0, 0), (lb, 0), (lb, hb1), (0, hb0)], 0.011, 0.0122)
    lhd, hh = _u(rng, 0.10, 0.14), _u(rng, 0.09, 0.12)
    handle = Mesh.concat([box(lhd, 0.025, 0.024, (-lhd / 2, hh * 0.15, 0.012)),
                          box(lhd, 0.025, 0.024, (-lhd / 2, hh * 0.85, 0.012)),
                          box(0.025, hh, 0.024, (-lhd + 0.0125, hh / 2, 0.012))])
    return {"blade": blade, "handle": handle}


def spatula(rng) -> Parts:
    """A random spatula: parts blade, handle."""
    lh, rh = _u(rng, 0.15, 0.21), _u(rng, 0.007, 0.011)
    lb, wb = _u(rng, 0.08, 0.11), _u(rng, 0.055, 0.08)
    handle = cylinder(rh, lh, (lh / 2, 0, rh), axis="x", n=10)
    blade = box(lb, wb, 0.002, (lh + lb / 2, 0, 0.001))
    return {"handle": handle, "blade": blade}


def trowel(rng) -> Parts:
    """A random trowel: parts blade, handle."""
    lh, rh = _u(rng, 0.10, 0.13), _u(rng, 0.012, 0.017)
    lb, wb = _u(rng, 0.11, 0.16), _u(rng, 0.055, 0.085)
    handle = cylinder(rh, lh, (lh / 2, 0, rh), axis="x", n=10)
    poly = np.array([(lh, -wb / 2), (lh + lb * 0.6, -wb / 2 * 0.9), (lh + lb, 0), (lh + lb * 0.6, wb / 2 * 0.9),
                     (lh, wb / 2)])
    blade = extrude(poly, 0.0, 0.002)
    return {"handle": handle, "blade": blade}


def shovel(rng) -> Parts:
    """A random shovel: parts blade, handle."""
    lh, rh = _u(rng, 0.85, 1.1), _u(rng, 0.015, 0.02)
    lb, wb = _u(rng, 0.24, 0.32), _u(rng, 0.19, 0.26)
    handle = Mesh.concat([cylinder(rh, lh, (lh / 2, 0, 0.02), axis="x", n=10),
                          cylinder(rh, 0.12, (0, 0, 0.02), axis="y", n=10)])
    blade = extrude([(lh, -wb / 2), (lh + lb * 0.8, -wb / 2), (lh + lb, 0), (lh + lb * 0.8, wb / 2),
                     (lh, wb / 2)], 0.0, 0.003)
    return {"handle": handle, "blade": blade}


def cart(rng) -> Parts:
    """A random cart: parts basket, frame, wheels, handle."""
    lx, ly, lz = _u(rng, 0.6, 0.9), _u(rng, 0.45, 0.6), _u(rng, 0.3, 0.45)
    z0 = _u(rng, 0.35, 0.5)
    t = 0.01
    basket = Mesh.concat([box(lx, ly, t, (0, 0, z0)), box(lx, t, lz, (0, ly / 2, z0 + lz / 2)),
                          box(lx, t, lz, (0, -ly / 2, z0 + lz / 2)), box(t, ly, lz, (lx / 2, 0, z0 + lz / 2)),
                          box(t, ly, lz, (-lx / 2, 0, z0 + lz / 2))])
    rw = _u(rng, 0.05, 0.08)
    legs = [box(0.025, 0.025, z0 - rw, (sx * lx * 0.4, sy * ly * 0.4, rw + (z0 - rw) / 2))
            for sx in (1, -1) for sy in (1, -1)]
    wheels = Mesh.concat([cylinder(rw, 0.03, (sx * lx * 0.4, sy * ly * 0.4, rw), axis="y", n=14)
                          for sx in (1, -1) for sy in (1, -1)])
    hz = z0 + lz + _u(rng, 0.05, 0.15)
    frame = Mesh.concat(legs + [tube(np.array([[-lx / 2, sy * ly / 2, z0 + lz], [-lx / 2 - 0.12, sy * ly / 2, hz]]),
                                     0.012, 6) for sy in (1, -1)])
    handle = cylinder(0.016, ly, (-lx / 2 - 0.12, 0, hz), axis="y", n=10)
    return {"basket": basket, "frame": frame, "wheels": wheels, "handle": handle}


def broom(rng) -> Parts:
    """A random broom: parts bristles, handle."""
    lh, rh = _u(rng, 1.1, 1.4), _u(rng, 0.011, 0.014)
    wb, hb, db = _u(rng, 0.24, 0.36), _u(rng, 0.07, 0.11), _u(rng, 0.04, 0.06)
    handle = Mesh.concat([cylinder(rh, lh, (lh / 2, 0, db / 2), axis="x", n=10),
                          box(0.04, wb, db, (lh + 0.02, 0, db / 2))])
    bristles = box(hb, wb * 0.97, db * 0.85, (lh + 0.04 + hb / 2, 0, db * 0.425))
    return {"handle": handle, "bristles": bristles}


def keyboard(rng) -> Parts:
    """A random keyboard: parts keys, frame."""
    lx, ly = _u(rng, 0.33, 0.46), _u(rng, 0.11, 0.16)
    hz = _u(rng, 0.015, 0.025)
    frame = box(lx, ly, hz, (0, 0, hz / 2))
    rows, cols = 5, int(rng.integers(12, 16))
    kx, ky = lx * 0.92 / cols, ly * 0.85 / rows
    keys = Mesh.concat([box(kx * 0.82, ky * 0.82, 0.008, (-lx * 0.46 + kx * (i + 0.5), -ly * 0.425 + ky * (j + 0.5),
                                                          hz + 0.004))
                        for i in range(cols) for j in range(rows)])
    return {"frame": frame, "keys": keys}


def button(rng) -> Parts:
    """A random button: parts cap, base."""
    rb, hb = _u(rng, 0.025, 0.05), _u(rng, 0.015, 0.03)
    base = cylinder(rb, hb, (0, 0, hb / 2), n=20) if rng.random() < 0.6 else box(2 * rb, 2 * rb, hb, (0, 0, hb / 2))
    rc = rb * _u(rng, 0.45, 0.75)
    cap = ellipsoid(rc, rc, _u(rng, 0.006, 0.016), (0, 0, hb), z_min=0.0)
    return {"base": base, "cap": cap}


def remote_control(rng) -> Parts:
    """A random remote control: parts buttons, body."""
    lx, ly, lz = _u(rng, 0.14, 0.21), _u(rng, 0.038, 0.055), _u(rng, 0.015, 0.025)
    body = box(lx, ly, lz, (0, 0, lz / 2))
    buttons = Mesh.concat([cylinder(0.0045, 0.004, (x, y, lz + 0.002), n=8)
                           for x in np.linspace(-lx * 0.3, lx * 0.35, 6) for y in (-ly * 0.25, 0, ly * 0.25)])
    return {"body": body, "buttons": buttons}


def computer_mouse(rng) -> Parts:
    """A random computer mouse: parts buttons, shell."""
    lx, ly, lz = _u(rng, 0.09, 0.125), _u(rng, 0.055, 0.07), _u(rng, 0.03, 0.042)
    dome = ellipsoid(lx / 2, ly / 2, lz, n=20, z_min=0.0)
    front = lx * _u(rng, 0.1, 0.2)
    buttons, shell = dome.split(lambda c: (c[:, 0] > front) & (c[:, 2] > lz * 0.35))
    return {"buttons": buttons, "shell": shell}


def laptop(rng) -> Parts:
    """A random laptop: parts screen, keys, base."""
    lx, ly, lz = _u(rng, 0.29, 0.37), _u(rng, 0.2, 0.25), _u(rng, 0.014, 0.02)
    base = box(lx, ly, lz, (0, 0, lz / 2))
    keys = box(lx * 0.85, ly * 0.45, 0.002, (0, ly * 0.12, lz + 0.001))
    ang = _u(rng, 0.2, 0.5)
    screen = box(lx, 0.006, ly, (0, 0, ly / 2)).transformed(rot_x(-ang), (0, ly / 2, lz))
    return {"base": base, "keys": keys, "screen": screen}


def monitor(rng) -> Parts:
    """A random monitor: parts screen, stand."""
    lx, lz, hz = _u(rng, 0.45, 0.7), _u(rng, 0.28, 0.42), _u(rng, 0.08, 0.15)
    screen = box(lx, _u(rng, 0.015, 0.04), lz, (0, 0, hz + lz / 2))
    stand = Mesh.concat([box(0.05, 0.03, hz + lz * 0.3, (0, 0.03, (hz + lz * 0.3) / 2)),
                         box(_u(rng, 0.18, 0.28), _u(rng, 0.14, 0.2), 0.012, (0, 0.03, 0.006))])
    return {"screen": screen, "stand": stand}


def smartphone(rng) -> Parts:
    """A random smartphone: parts screen, body."""
    lx, ly, lz = _u(rng, 0.13, 0.165), _u(rng, 0.065, 0.078), _u(rng, 0.007, 0.01)
    body = box(lx, ly, lz, (0, 0, lz / 2))
    screen = box(lx * 0.94, ly * 0.9, 0.0008, (0, 0, lz + 0.0004))
    return {"body": body, "screen": screen}


def watch(rng) -> Parts:
    """A random watch: parts face, strap."""
    rf, hf = _u(rng, 0.017, 0.024), _u(rng, 0.008, 0.013)
    ls, ws = _u(rng, 0.07, 0.1), _u(rng, 0.016, 0.022)
    round_face = rng.random() < 0.7
    face = cylinder(rf, hf, (0, 0, hf / 2), n=20) if round_face else box(2 * rf, 2.3 * rf, hf, (0, 0, hf / 2))
    strap = Mesh.concat([box(ws, ls, 0.003, (0, s * (rf + ls / 2 - 0.002), 0.0015)) for s in (1, -1)])
    return {"face": face, "strap": strap}


def headphones(rng) -> Parts:
    """A random headphones: parts cups, band."""
    rb, rc, tc = _u(rng, 0.075, 0.095), _u(rng, 0.03, 0.045), _u(rng, 0.02, 0.035)
    band = tube(arc((0, 0, rc), rb, 0.05, np.pi - 0.05, "xz", 16), _u(rng, 0.006, 0.01), 8)
    cups = Mesh.concat([cylinder(rc, tc, (s * (rb - tc / 2 + 0.01), 0, rc), axis="x", n=18) for s in (1, -1)])
    return {"band": band, "cups": cups}


def hat(rng) -> Parts:
    """A random hat: parts crown, brim."""
    rc, hc, rb = _u(rng, 0.085, 0.1), _u(rng, 0.08, 0.13), _u(rng, 0.12, 0.18)
    t = np.linspace(0, np.pi / 2, 6)
    crown = lathe([(rc, 0.004)] + [(rc * np.cos(x) ** 0.5 * 0.98 + 1e-4, 0.004 + hc * np.sin(x)) for x in t[1:]],
                  n=28)
    brim = lathe([(rc, 0.0), (rb, 0.0), (rb, 0.004), (rc, 0.004)], n=28)
    return {"crown": crown, "brim": brim}


def glasses(rng) -> Parts:
    """A random glasses: parts frame, lenses."""
    rl, br = _u(rng, 0.02, 0.028), _u(rng, 0.012, 0.02)
    lt = _u(rng, 0.12, 0.15)
    cx = rl + br / 2
    z = rl + 0.003
    frame = Mesh.concat([ring((s * cx, 0, z), rl, 0.0018, "xz", 18, 6) for s in (1, -1)]
                        + [tube(np.array([[-br / 2, 0, z + rl * 0.4], [br / 2, 0, z + rl * 0.4]]), 0.0018, 6)]
                        + [tube(np.array([[s * (cx + rl), 0, z], [s * (cx + rl + 0.005), lt, z - 0.01]]), 0.0018, 6)
                           for s in (1, -1)])
    lenses = Mesh.concat([cylinder(rl * 0.95, 0.0015, (s * cx, 0, z), axis="y", n=18) for s in (1, -1)])
    return {"frame": frame, "lenses": lenses}


def jar(rng) -> Parts:
    """A random jar: parts body, lid."""
    rad, h = _u(rng, 0.035, 0.06), _u(rng, 0.07, 0.14)
    rn = rad * _u(rng, 0.75, 0.95)
    body = lathe([(0, 0), (rad, 0), (rad, h * 0.85), (rn, h)], n=28)
    hl = _u(rng, 0.012, 0.02)
    lid = cylinder(rn * 1.04, hl, (0, 0, h + hl / 2), n=28)
    return {"body": body, "lid": lid}


def vase(rng) -> Parts:
    """A random vase: parts neck, body."""
    rad, h = _u(rng, 0.05, 0.09), _u(rng, 0.18, 0.35)
    k = _u(rng, 0.3, 0.6)
    s = np.linspace(0, 1, 12)
    prof = [(rad * (0.6 + 0.4 * np.sin(np.pi * x * 1.2)) * (1 - k * x ** 2) + 0.01, h * x) for x in s]
    full = lathe([(0, 0), *prof], n=28)
    zn = h * 0.75
    neck, body = full.split(lambda c: c[:, 2] > zn)
    return {"neck": neck, "body": body}


def soda_can(rng) -> Parts:
    """A random soda can: parts body, tab."""
    rad = _u(rng, 0.028, 0.034)
    h = _u(rng, 0.11, 0.16)
    body = lathe([(0, 0), (rad * 0.85, 0), (rad, 0.008), (rad, h - 0.012), (rad * 0.82, h), (0, h)], n=28)
    tab = box(0.02, 0.012, 0.0015, (rad * 0.35, 0, h + 0.001))
    return {"body": body, "tab": tab}


def plate(rng) -> Parts:
    """A random plate: parts face, rim."""
    rad = _u(rng, 0.09, 0.15)
    hr = _u(rng, 0.012, 0.025)
    full = lathe([(0, 0.004), (rad * 0.6, 0.004), (rad * 0.75, 0.006), (rad, hr), (rad, hr + 0.002),
                  (rad * 0.75, 0.008), (rad * 0.3, 0.0)][::-1], n=32)
    rim, face = full.split(lambda c: np.hypot(c[:, 0], c[:, 1]) > rad * 0.72)
    return {"face": face, "rim": rim}


def faucet(rng) -> Parts:
    """A random faucet: parts lever, spout, base."""
    hcol, rcol = _u(rng, 0.12, 0.25), _u(rng, 0.012, 0.02)
    base = cylinder(rcol * 1.8, 0.02, (0, 0, 0.01), n=16)
    reach = _u(rng, 0.1, 0.2)
    path = np.concatenate([np.linspace([0, 0, 0.02], [0, 0, hcol], 5),
                           arc((reach / 2, 0, hcol), reach / 2, np.pi, 0.2, "xz", 8)[1:]])
    spout = tube(path, rcol, 10)
    lever = box(_u(rng, 0.05, 0.09), 0.012, 0.01, (0, 0, 0)).transformed(rot_y(-0.3), (-0.03, 0, hcol * 0.55 + 0.02))
    lever = Mesh.concat([lever, cylinder(rcol * 1.1, 0.03, (0, 0, hcol * 0.55), n=12)])
    return {"base": base, "spout": spout, "lever": lever}


def door(rng) -> Parts:
    """A random door: parts handle, panel."""
    w, h, t = _u(rng, 0.75, 0.95), _u(rng, 1.95, 2.15), _u(rng, 0.035, 0.05)
    panel = box(w, t, h, (0, 0, h / 2))
    hz = _u(rng, 0.95, 1.1)
    hx = w / 2 - _u(rng, 0.06, 0.09)
    lever = [box(0.12, 0.02, 0.02, (hx - 0.05, s * (t / 2 + 0.05), hz)) for s in (1, -1)]
    rose = [cylinder(0.025, 0.05, (hx, s * (t / 2 + 0.025), hz), axis="y", n=12) for s in (1, -1)]
    return {"panel": panel, "handle": Mesh.concat(lever + rose)}


def drawer(rng) -> Parts:
    """A random drawer: parts handles, fronts, cabinet."""
    w, d, h = _u(rng, 0.45, 0.9), _u(rng, 0.35, 0.5), _u(rng, 0.5, 1.1)
    n = int(rng.integers(2, 5))
    cabinet = box(w, d, h, (0, 0, h / 2))
    gap = 0.015
    fh = (h - 0.06 - gap * (n + 1)) / n
    fronts, handles = [], []
    hw = _u(rng, 0.08, 0.16)
    for i in range(n):
        zc = 0.06 + gap * (i + 1) + fh * (i + 0.5)
        fronts.append(box(w - 2 * gap, 0.02, fh, (0, -d / 2 - 0.01, zc)))
        handles.append(box(hw, 0.025, 0.015, (0, -d / 2 - 0.0325, zc)))
    return {"cabinet": cabinet, "fronts": Mesh.concat(fronts), "handles": Mesh.concat(handles)}


def _legs(xy, top: float, r: float) -> Mesh:
    return Mesh.concat([cylinder(r, top, (x, y, top / 2), n=8) for x, y in xy])


def chair(rng) -> Parts:
    """A random chair: parts seat, backrest, legs."""
    w, d, hs = _u(rng, 0.4, 0.52), _u(rng, 0.4, 0.5), _u(rng, 0.42, 0.48)
    ts, hb = _u(rng, 0.03, 0.06), _u(rng, 0.35, 0.5)
    seat = box(w, d, ts, (0, 0, hs - ts / 2))
    legs = _legs([(sx * (w / 2 - 0.03), sy * (d / 2 - 0.03)) for sx in (1, -1) for sy in (1, -1)], hs - ts,
                 _u(rng, 0.012, 0.02))
    back = box(w, 0.03, hb, (0, 0, 0)).transformed(rot_x(-_u(rng, 0.0, 0.2)), (0, d / 2 - 0.015, hs + hb / 2))
    return {"seat": seat, "backrest": back, "legs": legs}


def stool(rng) -> Parts:
    """A random stool: parts seat, legs."""
    rs, hs, ts = _u(rng, 0.14, 0.2), _u(rng, 0.45, 0.78), _u(rng, 0.03, 0.05)
    seat = cylinder(rs, ts, (0, 0, hs - ts / 2), n=24)
    n = int(rng.integers(3, 5))
    spread = _u(rng, 1.0, 1.3)
    legs = Mesh.concat([tube(np.array([[rs * 0.75 * np.cos(a), rs * 0.75 * np.sin(a), hs - ts],
                                       [rs * spread * np.cos(a), rs * spread * np.sin(a), 0]]), 0.015, 8)
                        for a in np.linspace(0, 2 * np.pi, n, endpoint=False)])
    return {"seat": seat, "legs": legs}


def bench(rng) -> Parts:
    """A random bench: parts seat, legs."""
    w, d, hs = _u(rng, 1.1, 1.8), _u(rng, 0.32, 0.45), _u(rng, 0.42, 0.48)
    seat = box(w, d, 0.045, (0, 0, hs - 0.0225))
    legs = Mesh.concat([box(0.05, d * 0.9, hs - 0.045, (s * (w / 2 - 0.1), 0, (hs - 0.045) / 2)) for s in (1, -1)])
    return {"seat": seat, "legs": legs}


def sofa(rng) -> Parts:
    """A random sofa: parts seat, backrest, arms, base."""
    w, d, hs = _u(rng, 1.5, 2.2), _u(rng, 0.8, 0.95), _u(rng, 0.4, 0.46)
    hb, wa = _u(rng, 0.35, 0.5), _u(rng, 0.12, 0.2)
    base = box(w, d, hs - 0.15, (0, 0, (hs - 0.15) / 2))
    seat = box(w - 2 * wa, d - 0.2, 0.15, (0, -0.1, hs - 0.075))
    back = box(w, 0.2, hb, (0, d / 2 - 0.1, hs + hb / 2))
    arms = Mesh.concat([box(wa, d - 0.2, _u(rng, 0.18, 0.25), (s * (w / 2 - wa / 2), -0.1, hs + 0.08))
                        for s in (1, -1)])
    return {"seat": seat, "backrest": back, "arms": arms, "base": base}


def table(rng) -> Parts:
    """A random table: parts top, legs."""
    w, d, h = _u(rng, 0.8, 1.6), _u(rng, 0.6, 0.9), _u(rng, 0.45, 0.77)
    tt = _u(rng, 0.025, 0.05)
    top = box(w, d, tt, (0, 0, h - tt / 2))
    legs = _legs([(sx * (w / 2 - 0.06), sy * (d / 2 - 0.06)) for sx in (1, -1) for sy in (1, -1)], h - tt,
                 _u(rng, 0.02, 0.035))
    return {"top": top, "legs": legs}


def shelf(rng) -> Parts:
    """A random shelf: parts boards, sides."""
    w, d, h = _u(rng, 0.6, 1.2), _u(rng, 0.25, 0.4), _u(rng, 0.8, 1.9)
    n = int(rng.integers(3, 6))
    boards = Mesh.concat([box(w - 0.04, d, 0.02, (0, 0, 0.01 + i * (h - 0.02) / (n - 1))) for i in range(n)])
    sides = Mesh.concat([box(0.02, d, h, (s * (w / 2 - 0.01), 0, h / 2)) for s in (1, -1)])
    return {"boards": boards, "sides": sides}


def skateboard(rng) -> Parts:
    """A random skateboard: parts deck, trucks, wheels."""
    lx, ly = _u(rng, 0.7, 0.85), _u(rng, 0.19, 0.23)
    rw, zd = _u(rng, 0.025, 0.03), _u(rng, 0.09, 0.11)
    deck = extrude(rounded_rect(lx, ly, ly * 0.48), zd, zd + 0.012)
    wb = lx * 0.3
    trucks = Mesh.concat([box(0.05, ly * 0.8, zd - rw, (s * wb, 0, rw + (zd - rw) / 2)) for s in (1, -1)])
    wheels = Mesh.concat([cylinder(rw, 0.03, (sx * wb, sy * ly * 0.4, rw), axis="y", n=14)
                          for sx in (1, -1) for sy in (1, -1)])
    return {"deck": deck, "trucks": trucks, "wheels": wheels}


def surfboard(rng) -> Parts:
    """A random surfboard: parts deck, fin."""
    lx, ly, t = _u(rng, 1.7, 2.8), _u(rng, 0.45, 0.58), _u(rng, 0.05, 0.08)
    tt = np.linspace(0, 2 * np.pi, 32, endpoint=False)
    c = np.cos(tt)
    poly = np.c_[lx / 2 * c, ly / 2 * np.sin(tt) * np.where(c > 0, 1 - 0.5 * c ** 4, 1 - 0.2 * c ** 4)]
    fh = _u(rng, 0.08, 0.13)
    deck = extrude(poly, fh, fh + t)
    fin = extrude([(-lx * 0.42, -0.004), (-lx * 0.42 + 0.12, -0.004), (-lx * 0.42 + 0.12, 0.004),
                   (-lx * 0.42, 0.004)], 0, fh)
    return {"deck": deck, "fin": fin}


def _two_wheeler(rng, rw, tw, wbase, seat_h):
    wheels = Mesh.concat([ring((s * wbase / 2, 0, rw), rw, tw, "xz", 28, 8) for s in (1, -1)])
    return wheels


def bicycle(rng) -> Parts:
    """A random bicycle: parts saddle, handlebar, frame, wheels."""
    rw, wbase = _u(rng, 0.3, 0.36), _u(rng, 0.95, 1.1)
    wheels = _two_wheeler(rng, rw, 0.018, wbase, 0)
    rear, front = np.array([-wbase / 2, 0, rw]), np.array([wbase / 2, 0, rw])
    bb = np.array([-wbase * 0.05, 0, rw * 0.9])
    seat_top = np.array([-wbase * 0.2, 0, rw + _u(rng, 0.45, 0.6)])
    head = np.array([wbase * 0.32, 0, seat_top[2] - 0.02])
    tubes = [(rear, bb), (bb, seat_top), (rear, seat_top), (bb, head), (seat_top, head), (head, front)]
    frame = Mesh.concat([tube(np.array([a, b]), 0.016, 8) for a, b in tubes])
    saddle = ellipsoid(0.13, 0.07, 0.03, seat_top + [0, 0, 0.02], n=16)
    bar_c = head + [0.02, 0, _u(rng, 0.05, 0.15)]
    handlebar = Mesh.concat([cylinder(0.012, _u(rng, 0.45, 0.62), bar_c, axis="y", n=10),
                             tube(np.array([head, bar_c]), 0.014, 8)])
    return {"wheels": wheels, "frame": frame, "saddle": saddle, "handlebar": handlebar}


def motorcycle(rng) -> Parts:
    """A random motorcycle: parts seat, handlebar, body, wheels."""
    rw, wbase = _u(rng, 0.28, 0.34), _u(rng, 1.3, 1.55)
    wheels = _two_wheeler(rng, rw, _u(rng, 0.045, 0.07), wbase, 0)
    bz = rw + _u(rng, 0.15, 0.25)
    body = Mesh.concat([box(wbase * 0.55, 0.3, 0.35, (0, 0, bz)),
                        ellipsoid(0.25, 0.16, 0.12, (wbase * 0.12, 0, bz + 0.2)),
                        tube(np.array([[wbase / 2, 0, rw], [wbase * 0.35, 0, bz + 0.35]]), 0.03, 8)])
    seat = box(_u(rng, 0.45, 0.65), 0.28, 0.08, (-wbase * 0.2, 0, bz + 0.215))
    bar_c = np.array([wbase * 0.33, 0, bz + 0.42])
    handlebar = cylinder(0.015, _u(rng, 0.6, 0.8), bar_c, axis="y", n=10)
    return {"wheels": wheels, "body": body, "seat": seat, "handlebar": handlebar}


def dart(rng) -> Parts:
    """A random dart: parts point, barrel, flights."""
    lb, rb = _u(rng, 0.04, 0.055), _u(rng, 0.0035, 0.005)
    lp = _u(rng, 0.025, 0.035)
    z = 0.015
    barrel = cylinder(rb, lb, (lb / 2, 0, z), axis="x", n=10)
    point = cylinder(0.0012, lp, (lb + lp / 2, 0, z), axis="x", n=6, r_top=0.0003)
    lf = _u(rng, 0.03, 0.04)
    flights = Mesh.concat([box(lf, 0.03, 0.0008, (-lf / 2 - 0.02, 0, z)), box(lf, 0.0008, 0.03, (-lf / 2 - 0.02, 0, z)),
                           cylinder(0.0015, 0.03, (-0.01, 0, z), axis="x", n=6)])
    return {"point": point, "barrel": barrel, "flights": flights}


#: Mesh builder of every category (keys equal vocabulary.CATEGORIES).
BUILDERS: dict[str, Callable[[np.random.Generator], Parts]] = {
    f.__name__: f
    for f in (mug, cup, bowl, spoon, bottle, knife, fork, scissors, hammer, screwdriver, wrench, pliers, kettle,
              teapot, pitcher, pot, pan, sponge, brush, toothbrush, saw, spatula, trowel, shovel, cart, broom,
              keyboard, button, remote_control, computer_mouse, laptop, monitor, smartphone, watch, headphones,
              hat, glasses, jar, vase, soda_can, plate, faucet, door, drawer, chair, stool, bench, sofa, table,
              shelf, skateboard, surfboard, bicycle, motorcycle, dart)
}


def build_object(category: str, rng: np.random.Generator) -> Parts:
    """Parts of one random instance of `category`, resting on z=0 and centred in xy."""
    if category not in BUILDERS:
        raise ValueError(f"unknown category {category!r}; known: {sorted(BUILDERS)}")
    parts = BUILDERS[category](rng)
    allv = np.concatenate([m.v[np.unique(m.f)] for m in parts.values()])
    lo, hi = allv.min(axis=0), allv.max(axis=0)
    shift = np.array([-(lo[0] + hi[0]) / 2, -(lo[1] + hi[1]) / 2, -lo[2]])
    return {k: m.transformed(t=shift) for k, m in parts.items()}
