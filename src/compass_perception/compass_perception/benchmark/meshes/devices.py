"""Electronics and wearables.

Each builder returns its parts in its resting pose on the z=0 plane, z up, with metric sizes drawn
per instance from realistic ranges.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from .primitives import Mesh, Parts, _u, arc, box, cylinder, ellipsoid, lathe, ring, rot_x, tube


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


#: This family's builders by category name.
BUILDERS: dict[str, Callable[[np.random.Generator], Parts]] = {
    f.__name__: f
    for f in (
        keyboard, button, remote_control, computer_mouse, laptop, monitor, smartphone, watch,
        headphones, hat, glasses
    )
}
