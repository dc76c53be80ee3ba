"""Synthetic objects with known geometry on a table (z up, table at z = 0) for tests and benchmarks.

Each object is surface-sampled uniformly and carries its exact signed distance function (negative inside)
and a part label per point, so that tests can check contacts against the true surface and give parts an
affordance. Shapes: box, closed cylinder, mug (open hollow cylinder with a torus-segment handle on +x),
knife (handle box plus a thin blade box, lying flat).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

Sdf = Callable[[np.ndarray], np.ndarray]


@dataclass
class SyntheticObject:
    """One object: points (N, 3), part index per point (N,), part names, its SDF and its pose."""

    name: str
    points: np.ndarray
    parts: np.ndarray
    part_names: tuple[str, ...]
    sdf: Sdf

    def part_mask(self, name: str) -> np.ndarray:
        """(N,) bool: points on the named part."""
        return self.parts == self.part_names.index(name)


@dataclass
class SyntheticScene:
    """Objects on a table: per-object points with instance ids, and the whole-scene cloud."""

    objects: list[SyntheticObject]
    table_points: np.ndarray

    @property
    def points(self) -> np.ndarray:
        """(N, 3) points of all objects, object by object."""
        return np.concatenate([o.points for o in self.objects])

    @property
    def instance(self) -> np.ndarray:
        """(N,) instance id (the object's index) per point."""
        return np.concatenate([np.full(len(o.points), k, dtype=np.int64) for k, o in enumerate(self.objects)])

    @property
    def scene_points(self) -> np.ndarray:
        """(S, 3) objects and table together, as a scene cloud from the perception stage."""
        return np.concatenate([self.points, self.table_points])

    def sdf(self, points: np.ndarray) -> np.ndarray:
        """Signed distance (P,) to the union of the objects."""
        return np.min(np.stack([o.sdf(points) for o in self.objects]), axis=0)


# --------------------------------------------------------------------------- SDFs and pose helpers


def _to_local(points: np.ndarray, centre: np.ndarray, yaw: float) -> np.ndarray:
    c, s = np.cos(yaw), np.sin(yaw)
    d = np.asarray(points, dtype=np.float64) - centre
    return np.stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1], d[:, 2]], axis=1)


def _to_world(local: np.ndarray, centre: np.ndarray, yaw: float) -> np.ndarray:
    c, s = np.cos(yaw), np.sin(yaw)
    world = np.stack([c * local[:, 0] - s * local[:, 1], s * local[:, 0] + c * local[:, 1], local[:, 2]], axis=1)
    return world + centre


def box_sdf(local: np.ndarray, centre: np.ndarray, half: np.ndarray) -> np.ndarray:
    """SDF of an axis-aligned box (in local coordinates)."""
    q = np.abs(local - centre) - half
    return np.linalg.norm(np.maximum(q, 0.0), axis=1) + np.minimum(q.max(axis=1), 0.0)


def cylinder_sdf(local: np.ndarray, radius: float, z0: float, z1: float) -> np.ndarray:
    """SDF of a closed cylinder about the local z axis from z0 to z1."""
    dr = np.linalg.norm(local[:, :2], axis=1) - radius
    dz = np.abs(local[:, 2] - (z0 + z1) / 2) - (z1 - z0) / 2
    q = np.stack([dr, dz], axis=1)
    return np.linalg.norm(np.maximum(q, 0.0), axis=1) + np.minimum(q.max(axis=1), 0.0)


def torus_y_sdf(local: np.ndarray, centre: np.ndarray, major: float, minor: float) -> np.ndarray:
    """SDF of a torus whose axis is parallel to y, centred at `centre`."""
    d = local - centre
    ring = np.linalg.norm(d[:, [0, 2]], axis=1) - major
    return np.sqrt(ring**2 + d[:, 1] ** 2) - minor


# --------------------------------------------------------------------------- surface samplers (local frame)


def _sample_box(n: int, centre: np.ndarray, half: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    areas = np.array([half[1] * half[2], half[0] * half[2], half[0] * half[1]]).repeat(2)
    face = rng.choice(6, size=n, p=areas / areas.sum())
    u = rng.uniform(-1, 1, size=(n, 3)) * half
    axis, sign = face // 2, np.where(face % 2 == 0, 1.0, -1.0)
    u[np.arange(n), axis] = sign * half[axis]
    return u + centre


def _sample_cylinder(n: int, radius: float, z0: float, z1: float, rng: np.random.Generator) -> np.ndarray:
    wall, cap = 2 * np.pi * radius * (z1 - z0), np.pi * radius**2
    kind = rng.choice(3, size=n, p=np.array([wall, cap, cap]) / (wall + 2 * cap))
    theta = rng.uniform(0, 2 * np.pi, n)
    r = np.where(kind == 0, radius, radius * np.sqrt(rng.uniform(0, 1, n)))
    z = np.where(kind == 0, rng.uniform(z0, z1, n), np.where(kind == 1, z0, z1))
    return np.stack([r * np.cos(theta), r * np.sin(theta), z], axis=1)


def _sample_torus_y(n: int, centre: np.ndarray, major: float, minor: float, rng: np.random.Generator) -> np.ndarray:
    out = np.zeros((0, 3))
    while len(out) < n:  # rejection on the area element (major + minor cos v) gives a uniform surface density
        u, v = rng.uniform(0, 2 * np.pi, (2, 2 * n))
        keep = rng.uniform(0, major + minor, 2 * n) < major + minor * np.cos(v)
        u, v = u[keep], v[keep]
        ring = major + minor * np.cos(v)
        pts = np.stack([ring * np.cos(u), minor * np.sin(v), ring * np.sin(u)], axis=1) + centre
        out = np.concatenate([out, pts])
    return out[:n]


def _on_surface(candidates: np.ndarray, labels: np.ndarray, sdf: Sdf, n: int, rng: np.random.Generator):
    keep = np.abs(sdf(candidates)) < 1e-6
    candidates, labels = candidates[keep], labels[keep]
    if len(candidates) < n:
        raise RuntimeError(f"surface sampling produced {len(candidates)} points, fewer than {n}: oversample more")
    idx = rng.choice(len(candidates), size=n, replace=False)
    return candidates[idx], labels[idx]


# --------------------------------------------------------------------------- objects


def make_box(n: int, xy=(0.0, 0.0), size=(0.05, 0.05, 0.08), yaw: float = 0.0, seed: int = 0) -> SyntheticObject:
    """A box standing on the table; one part, "body"."""
    rng = np.random.default_rng(seed)
    centre = np.array([*xy, 0.0])
    half = np.asarray(size, dtype=np.float64) / 2
    box_centre = np.array([0.0, 0.0, half[2]])
    local = _sample_box(n, box_centre, half, rng)

    def sdf(p: np.ndarray) -> np.ndarray:
        return box_sdf(_to_local(p, centre, yaw), box_centre, half)

    return SyntheticObject("box", _to_world(local, centre, yaw), np.zeros(n, dtype=np.int64), ("body",), sdf)


def make_cylinder(n: int, xy=(0.0, 0.0), radius: float = 0.03, height: float = 0.1, seed: int = 0) -> SyntheticObject:
    """A closed cylinder standing on the table; one part, "body"."""
    rng = np.random.default_rng(seed)
    centre = np.array([*xy, 0.0])
    local = _sample_cylinder(n, radius, 0.0, height, rng)

    def sdf(p: np.ndarray) -> np.ndarray:
        return cylinder_sdf(_to_local(p, centre, 0.0), radius, 0.0, height)

    return SyntheticObject("cylinder", local + centre, np.zeros(n, dtype=np.int64), ("body",), sdf)


def make_mug(
    n: int,
    xy=(0.0, 0.0),
    radius: float = 0.032,
    height: float = 0.095,
    wall: float = 0.004,
    handle_major: float = 0.028,
    handle_minor: float = 0.006,
    yaw: float = 0.0,
    seed: int = 0,
) -> SyntheticObject:
    """A mug: open hollow cylinder (parts "body") with a C-shaped handle ("handle") on its local +x side."""
    rng = np.random.default_rng(seed)
    centre = np.array([*xy, 0.0])
    torus_centre = np.array([radius, 0.0, height / 2])

    def body_sdf(local: np.ndarray) -> np.ndarray:
        outer = cylinder_sdf(local, radius, 0.0, height)
        inner = cylinder_sdf(local, radius - wall, wall, height + 1.0)
        return np.maximum(outer, -inner)

    def local_sdf(local: np.ndarray) -> np.ndarray:
        # Only the outer half of the torus is a handle; it is cut inside the wall, not in the cavity.
        handle = np.maximum(
            torus_y_sdf(local, torus_centre, handle_major, handle_minor), (radius - wall / 2) - local[:, 0]
        )
        return np.minimum(body_sdf(local), handle)

    m = 8 * n
    cands = np.concatenate(
        [
            _sample_cylinder(m, radius, 0.0, height, rng),
            _sample_cylinder(m, radius - wall, wall, height, rng),
            _sample_torus_y(m // 2, torus_centre, handle_major, handle_minor, rng),
        ]
    )
    labels = np.concatenate([np.zeros(2 * m, dtype=np.int64), np.ones(m // 2, dtype=np.int64)])
    # Area-weighted mixing: sample counts above are not proportional to areas, so thin them by area.
    # Total area of each candidate source (caps included: rejected points still represented area).
    inner = radius - wall
    areas = np.array(
        [
            2 * np.pi * radius * height + 2 * np.pi * radius**2,
            2 * np.pi * inner * (height - wall) + 2 * np.pi * inner**2,
            4 * np.pi**2 * handle_major * handle_minor,
        ]
    )
    per_sample = areas / np.array([m, m, m // 2])
    source = np.concatenate([np.zeros(m, int), np.ones(m, int), np.full(m // 2, 2)])
    keep = rng.uniform(0, 1, len(cands)) < per_sample[source] / per_sample.max()
    local, parts = _on_surface(cands[keep], labels[keep], local_sdf, n, rng)

    def sdf(p: np.ndarray) -> np.ndarray:
        return local_sdf(_to_local(p, centre, yaw))

    return SyntheticObject("mug", _to_world(local, centre, yaw), parts, ("body", "handle"), sdf)


def make_knife(n: int, xy=(0.0, 0.0), yaw: float = 0.0, seed: int = 0) -> SyntheticObject:
    """A knife lying flat: handle box ("handle", 10 x 2.2 x 1.8 cm) and a 2 mm thin blade ("blade")."""
    rng = np.random.default_rng(seed)
    centre = np.array([*xy, 0.0])
    h_centre, h_half = np.array([-0.05, 0.0, 0.009]), np.array([0.05, 0.011, 0.009])
    b_centre, b_half = np.array([0.06, 0.0, 0.001]), np.array([0.06, 0.0125, 0.001])

    def local_sdf(local: np.ndarray) -> np.ndarray:
        return np.minimum(box_sdf(local, h_centre, h_half), box_sdf(local, b_centre, b_half))

    m = 4 * n
    cands = np.concatenate([_sample_box(m, h_centre, h_half, rng), _sample_box(m, b_centre, b_half, rng)])
    labels = np.concatenate([np.zeros(m, dtype=np.int64), np.ones(m, dtype=np.int64)])
    areas = np.array(
        [
            8 * (h_half[0] * h_half[1] + h_half[0] * h_half[2] + h_half[1] * h_half[2]),
            8 * (b_half[0] * b_half[1] + b_half[0] * b_half[2] + b_half[1] * b_half[2]),
        ]
    )
    keep = rng.uniform(0, 1, 2 * m) < np.repeat(areas / areas.max(), m)
    local, parts = _on_surface(cands[keep], labels[keep], local_sdf, n, rng)

    def sdf(p: np.ndarray) -> np.ndarray:
        return local_sdf(_to_local(p, centre, yaw))

    return SyntheticObject("knife", _to_world(local, centre, yaw), parts, ("handle", "blade"), sdf)


def make_table(objects: list[SyntheticObject], extent: float = 0.5, spacing: float = 0.01, seed: int = 0) -> np.ndarray:
    """Table points on z = 0 over a square of side `extent`, on a jittered grid, minus the objects' footprints."""
    rng = np.random.default_rng(seed)
    ticks = np.arange(-extent / 2, extent / 2, spacing)
    gx, gy = np.meshgrid(ticks, ticks)
    pts = np.stack([gx.ravel(), gy.ravel(), np.zeros(gx.size)], axis=1)
    pts[:, :2] += rng.uniform(-0.3, 0.3, (len(pts), 2)) * spacing
    if objects:
        sdf = np.min(np.stack([o.sdf(pts) for o in objects]), axis=0)
        pts = pts[sdf > 0.003]  # the camera cannot see the table under an object
    return pts


#: One of each shape, alone at the origin, in the poses the grasp tests and benchmarks use (2048 points).
SINGLE_OBJECTS: dict[str, Callable[[], SyntheticObject]] = {
    "box": lambda: make_box(2048, size=(0.05, 0.06, 0.09), yaw=0.4, seed=1),
    "cylinder": lambda: make_cylinder(2048, radius=0.03, height=0.11, seed=2),
    "mug": lambda: make_mug(2048, yaw=0.7, seed=3),
    "knife": lambda: make_knife(2048, yaw=-0.3, seed=4),
}


def seen_from(obj: SyntheticObject, camera: np.ndarray) -> np.ndarray:
    """The object's points whose outward SDF gradient faces `camera` (3,): what one view of it sees."""
    eps = 1e-5
    grad = np.stack([(obj.sdf(obj.points + eps * e) - obj.sdf(obj.points - eps * e)) / (2 * eps) for e in np.eye(3)],
                    axis=1)
    return obj.points[np.einsum("ij,ij->i", grad, np.asarray(camera) - obj.points) > 0]


def four_object_scene(n_per_object: int = 2048, seed: int = 0, table_spacing: float = 0.01) -> SyntheticScene:
    """Mug, box, cylinder and knife on a table (instances 0..3), the layout of the grasp benchmark."""
    objects = [
        make_mug(n_per_object, xy=(0.0, 0.0), seed=seed),
        make_box(n_per_object, xy=(0.0, 0.16), size=(0.05, 0.06, 0.09), yaw=0.3, seed=seed + 1),
        make_cylinder(n_per_object, xy=(-0.15, -0.02), radius=0.03, height=0.11, seed=seed + 2),
        make_knife(n_per_object, xy=(0.02, -0.16), yaw=0.2, seed=seed + 3),
    ]
    return SyntheticScene(objects, make_table(objects, spacing=table_spacing, seed=seed + 4))
