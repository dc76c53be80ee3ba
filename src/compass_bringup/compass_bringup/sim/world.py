"""A pybullet tabletop: table, objects from meshes or URDFs, settling, an RGB-D camera.

World frame = the benchmark's table frame: z up, table top at z = 0. Meshes become dynamic bodies made
of convex pieces (each part cut into clusters of faces, one convex hull each), since bullet's dynamic
bodies collide as convex shapes: a mug wall stays a wall instead of a filled cylinder. URDFs load as
they are. The camera renders with pybullet's TinyRenderer from the stack's pinhole model (Intrinsics,
OpenCV centre convention) and a camera-to-world pose in OpenCV axes.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pybullet as pb
from compass_common.camera import Intrinsics
from scipy.cluster.vq import kmeans2

#: The stack's cameras stand 0.4 - 1.2 m from the table; bullet's depth buffer is exact enough there.
NEAR, FAR = 0.05, 4.0
TIME_STEP = 1 / 240


@dataclass
class SimObject:
    """One body on the table; `parts` maps part name -> (P,3) surface points in the body frame (or empty).

    `hull` holds the (H,3) vertices of its collision shapes in the body frame, from which its true lowest
    point follows (bullet's AABB of a rotated compound body is loose by centimetres).
    """

    name: str
    category: str | None
    body: int
    parts: dict[str, np.ndarray] = field(default_factory=dict)
    hull: np.ndarray | None = None


@dataclass
class RenderedFrame:
    """rgb (H,W,3) uint8, depth_m (H,W) float32 (NaN where nothing was hit), body (H,W) int (-1 background)."""

    rgb: np.ndarray
    depth_m: np.ndarray
    body: np.ndarray


def write_obj(path: Path, v: np.ndarray, f: np.ndarray) -> Path:
    """Write a triangle mesh as a Wavefront OBJ (what pybullet reads)."""
    lines = [f"v {a:.6f} {b:.6f} {c:.6f}" for a, b, c in v]
    lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in f]
    path.write_text("\n".join(lines) + "\n")
    return path


#: pybullet's createCollisionShapeArray keeps at most 16 shapes (the rest are dropped silently).
MAX_PIECES = 16
PIECE_SIZE = 0.025


def piece_counts(parts: list[np.ndarray], piece: float = PIECE_SIZE, budget: int = MAX_PIECES) -> list[int]:
    """How many convex pieces each part (its (V,3) vertices) gets: about `piece` metres each, `budget` in all."""
    want = np.array([max(1.0, np.ceil(np.linalg.norm(np.ptp(v, axis=0)) / piece)) for v in parts])
    if want.sum() > budget:
        want = np.maximum(1, np.floor(want * (budget - len(parts)) / want.sum()) + (want > 1))
    while want.sum() > budget:
        want[np.argmax(want)] -= 1
    return [int(k) for k in want]


def convex_pieces(v: np.ndarray, f: np.ndarray, k: int, seed: int = 0) -> list[tuple[np.ndarray, np.ndarray]]:
    """Cut a mesh into k clusters of faces: each cluster's (vertices, faces), one convex hull each."""
    if k == 1 or len(f) < 4 * k:
        return [(v, f)]
    _, label = kmeans2(v[f].mean(axis=1), k, minit="++", seed=seed)
    out = []
    for c in range(k):
        faces = f[label == c]
        idx, inverse = np.unique(faces, return_inverse=True)
        if len(idx) >= 4:
            out.append((v[idx], inverse.reshape(-1, 3)))
    return [_thicken(pv, pf) for pv, pf in out] or [_thicken(v, f)]


def _thicken(v: np.ndarray, f: np.ndarray, min_thickness: float = 0.002) -> tuple[np.ndarray, np.ndarray]:
    """A flat piece (a dart's flights, a blade's facet) gets `min_thickness`: a flat hull collides with nothing."""
    centred = v - v.mean(axis=0)
    thin = np.linalg.svd(centred, full_matrices=False)[2][-1]
    if np.ptp(centred @ thin) >= min_thickness:
        return v, f
    offset = thin * min_thickness / 2
    return np.concatenate([v - offset, v + offset]), np.concatenate([f, f + len(v)])


class World:
    """A pybullet DIRECT client holding one tabletop scene."""

    def __init__(self, folder: Path, table_half: float = 0.6, table_centre=(0.0, 0.0),
                 table_colour=(196, 168, 128)):
        self.folder = Path(folder)
        self.folder.mkdir(parents=True, exist_ok=True)
        self.client = pb.connect(pb.DIRECT)
        pb.setGravity(0, 0, -9.81, physicsClientId=self.client)
        pb.setPhysicsEngineParameter(fixedTimeStep=TIME_STEP, numSolverIterations=80, physicsClientId=self.client)
        self.objects: list[SimObject] = []
        self._n_files = 0
        half = [table_half, table_half, 0.025]
        col = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=half, physicsClientId=self.client)
        vis = pb.createVisualShape(pb.GEOM_BOX, halfExtents=half, rgbaColor=[*(np.array(table_colour) / 255), 1],
                                   physicsClientId=self.client)
        self.table = pb.createMultiBody(0, col, vis, [table_centre[0], table_centre[1], -0.025],
                                        physicsClientId=self.client)
        pb.changeDynamics(self.table, -1, lateralFriction=0.6, physicsClientId=self.client)
        self.table_half = table_half
        self.table_centre = np.asarray(table_centre, float)

    def close(self) -> None:
        """Disconnect the client."""
        pb.disconnect(self.client)

    def step(self, n: int = 1) -> None:
        """Advance the simulation by n steps of TIME_STEP."""
        for _ in range(n):
            pb.stepSimulation(physicsClientId=self.client)

    # ------------------------------------------------------------------ objects
    def _file(self, v: np.ndarray, f: np.ndarray) -> str:
        self._n_files += 1
        return str(write_obj(self.folder / f"piece_{self._n_files:05d}.obj", v, f))

    def add_mesh_object(self, name: str, category: str | None, parts: list[tuple[str, np.ndarray, np.ndarray]],
                        colours: list[tuple[float, float, float]], mass: float, friction: float = 0.6,
                        position=None) -> SimObject:
        """A dynamic body from part meshes (name, (V,3) vertices, (F,3) faces) given in the world frame.

        The body frame is the parts' mean vertex, axis-aligned with the world; `position` (3,) moves that
        frame elsewhere (default: where the vertices are).
        """
        allv = np.concatenate([p[1] for p in parts])
        origin = allv.mean(axis=0)
        col_files, vis_files, rgba, hull = [], [], [], []
        counts = piece_counts([p[1] for p in parts])
        for (_, v, f), c, k in zip(parts, colours, counts, strict=True):
            local = v - origin
            vis_files.append(self._file(local, f))
            rgba.append([*np.asarray(c, float) / 255, 1.0])
            for pv, pf in convex_pieces(local, f, k):
                col_files.append(self._file(pv, pf))
                hull.append(pv)
        col = pb.createCollisionShapeArray([pb.GEOM_MESH] * len(col_files), fileNames=col_files,
                                           physicsClientId=self.client)
        vis = pb.createVisualShapeArray([pb.GEOM_MESH] * len(vis_files), fileNames=vis_files, rgbaColors=rgba,
                                        physicsClientId=self.client)
        pos = origin if position is None else np.asarray(position, float)
        body = pb.createMultiBody(mass, col, vis, list(pos), physicsClientId=self.client)
        pb.changeDynamics(body, -1, lateralFriction=friction, spinningFriction=0.001, rollingFriction=0.0001,
                          physicsClientId=self.client)
        samples = {n: (v - origin)[np.random.default_rng(0).choice(len(v), min(len(v), 2000), replace=False)]
                   for n, v, _ in parts}
        obj = SimObject(name, category, body, samples, np.concatenate(hull))
        self.objects.append(obj)
        return obj

    def add_urdf_object(self, name: str, category: str | None, urdf: Path, position, quat) -> SimObject:
        """A body from a URDF file, loaded as it is (a missing visual mesh is replaced by its collision mesh)."""
        urdf = Path(urdf)
        text = urdf.read_text()
        names = re.findall(r'filename="([^"]+)"', text)
        missing = [n for n in names if not (urdf.parent / n).is_file()]
        present = [n for n in names if (urdf.parent / n).is_file()]
        if missing:
            if not present:
                raise ValueError(f"{urdf}: none of its meshes {names} exist")
            for n in set(names):
                use = urdf.parent / (n if n in present else present[-1])
                text = text.replace(f'filename="{n}"', f'filename="{use.resolve()}"')
            self._n_files += 1
            urdf = self.folder / f"patched_{self._n_files:05d}.urdf"
            urdf.write_text(text)
        body = pb.loadURDF(str(urdf), list(position), list(quat), physicsClientId=self.client)
        obj = SimObject(name, category, body, hull=self._urdf_hull(body))
        self.objects.append(obj)
        return obj

    def _urdf_hull(self, body: int) -> np.ndarray | None:
        """Base-link collision vertices of a URDF body in its pose's (inertial) frame; None if bullet has none."""
        try:
            n, verts = pb.getMeshData(body, -1, physicsClientId=self.client)
        except pb.error:
            return None
        return np.asarray(verts, float) if n else None

    def lowest(self, obj: SimObject) -> float:
        """World z of the object's lowest collision vertex (its AABB's floor when bullet gives no vertices)."""
        if obj.hull is None or not len(obj.hull):
            return float(self.aabb(obj.body)[0][2])
        t = self.pose(obj.body)
        return float((obj.hull @ t[2, :3]).min() + t[2, 3])

    def aabb(self, body: int) -> tuple[np.ndarray, np.ndarray]:
        """World-frame bounds (lo, hi) of a body."""
        lo, hi = pb.getAABB(body, -1, physicsClientId=self.client)
        return np.array(lo), np.array(hi)

    def pose(self, body: int) -> np.ndarray:
        """(4,4) body-to-world transform."""
        pos, quat = pb.getBasePositionAndOrientation(body, physicsClientId=self.client)
        t = np.eye(4)
        t[:3, :3] = np.array(pb.getMatrixFromQuaternion(quat)).reshape(3, 3)
        t[:3, 3] = pos
        return t

    def settle(self, max_steps: int = 720, speed: float = 0.005) -> int:
        """Step until every object is nearly still (or max_steps); returns the steps taken."""
        for n in range(1, max_steps + 1):
            self.step()
            if n % 24 == 0 and n >= 96:
                fast = [np.linalg.norm(pb.getBaseVelocity(o.body, physicsClientId=self.client)[0]) > speed
                        for o in self.objects]
                if not any(fast):
                    return n
        return max_steps

    def on_table(self, obj: SimObject, floor: float = -0.03) -> bool:
        """The object's centre is over the table and its lowest point above `floor` (world z)."""
        lo, hi = self.aabb(obj.body)
        centre = (lo + hi) / 2
        inside = (np.abs(centre[:2] - self.table_centre) <= self.table_half).all()
        return bool(inside and self.lowest(obj) > floor)

    def contacts(self, a: int, b: int, link_a: int | None = None) -> int:
        """Number of contact points between bodies a and b (optionally only a's link `link_a`)."""
        kw = {} if link_a is None else {"linkIndexA": link_a}
        return len(pb.getContactPoints(a, b, physicsClientId=self.client, **kw))

    # ------------------------------------------------------------------ camera
    def render(self, cam_to_world: np.ndarray, intr: Intrinsics, light=(0.3, 0.2, 1.0)) -> RenderedFrame:
        """RGB-D + body ids seen from `cam_to_world` (OpenCV axes: x right, y down, z forward)."""
        w, h = intr.width, intr.height
        gl_cam = cam_to_world @ np.diag([1.0, -1.0, -1.0, 1.0])  # OpenGL camera: y up, looking along -z
        view = np.linalg.inv(gl_cam)
        # OpenGL samples pixel (u, v) at (u + 0.5, v + 0.5); the OpenCV centre convention puts it at (u, v).
        proj = np.zeros((4, 4))
        proj[0, 0] = 2 * intr.fx / w
        proj[0, 2] = 1 - 2 * (intr.cx + 0.5) / w
        proj[1, 1] = 2 * intr.fy / h
        proj[1, 2] = 2 * (intr.cy + 0.5) / h - 1
        proj[2, 2] = -(FAR + NEAR) / (FAR - NEAR)
        proj[2, 3] = -2 * FAR * NEAR / (FAR - NEAR)
        proj[3, 2] = -1
        _, _, rgba, zbuf, seg = pb.getCameraImage(
            w, h, viewMatrix=view.T.reshape(-1).tolist(), projectionMatrix=proj.T.reshape(-1).tolist(),
            lightDirection=list(light), shadow=0, renderer=pb.ER_TINY_RENDERER, physicsClientId=self.client)
        rgba = np.asarray(rgba, np.uint8).reshape(h, w, 4)
        zbuf = np.asarray(zbuf, np.float64).reshape(h, w)
        seg = np.asarray(seg, np.int64).reshape(h, w)
        depth = FAR * NEAR / (FAR - (FAR - NEAR) * zbuf)
        depth[zbuf >= 1.0 - 1e-7] = np.nan
        return RenderedFrame(rgba[..., :3].copy(), depth.astype(np.float32), np.where(seg >= 0, seg & 0xFFFFFF, -1))
