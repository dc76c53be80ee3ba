"""Fixtures, furniture, boards and two-wheelers.

Each builder returns its parts in its resting pose on the z=0 plane, z up, with metric sizes drawn
per instance from realistic ranges.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from .primitives import Mesh, Parts, _u, arc, box, cylinder, ellipsoid, extrude, ring, rot_x, rot_y, rounded_rect, tube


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


#: This family's builders by category name.
BUILDERS: dict[str, Callable[[np.random.Generator], Parts]] = {
    f.__name__: f
    for f in (
        faucet, door, drawer, chair, stool, bench, sofa, table, shelf, skateboard, surfboard, bicycle,
        motorcycle
    )
}
