"""Kitchen and tableware objects: vessels, cutlery, cookware, containers.

Each builder returns its parts in its resting pose on the z=0 plane, z up, with metric sizes drawn
per instance from realistic ranges.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from .primitives import (
    Mesh,
    Parts,
    _handle_arc,
    _u,
    arc,
    box,
    cylinder,
    ellipsoid,
    extrude,
    lathe,
    rot_y,
    tube,
    wall_profile,
)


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


#: This family's builders by category name.
BUILDERS: dict[str, Callable[[np.random.Generator], Parts]] = {
    f.__name__: f
    for f in (
        mug, cup, bowl, spoon, bottle, knife, fork, kettle, teapot, pitcher, pot, pan, jar, vase,
        soda_can, plate
    )
}
