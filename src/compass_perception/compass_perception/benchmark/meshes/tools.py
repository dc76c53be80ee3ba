"""Hand tools, cleaning tools and the dart.

Each builder returns its parts in its resting pose on the z=0 plane, z up, with metric sizes drawn
per instance from realistic ranges.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from .primitives import Mesh, Parts, _u, box, cylinder, extrude, ring, rot_z, tube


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


#: This family's builders by category name.
BUILDERS: dict[str, Callable[[np.random.Generator], Parts]] = {
    f.__name__: f
    for f in (
        scissors, hammer, screwdriver, wrench, pliers, sponge, brush, toothbrush, saw, spatula, trowel,
        shovel, cart, broom, dart
    )
}
