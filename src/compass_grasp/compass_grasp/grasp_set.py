"""GraspSet: a batch of parallel-jaw grasps in the graspnetAPI / AnyGrasp form, and its operations.

Per grasp: `scores` (final ranking score), `grasp_scores` (geometric confidence in [0, 1]),
`affordances` (affordance at the grasp in [0, 1]), `widths` (opening), `heights` (finger extent along z),
`depths` (finger depth past the grasp centre), `rotations` (G, 3, 3) whose columns are the gripper axes
(x = approach, y = closing, z = x cross y) in the cloud's frame, `translations` (G, 3) (grasp centre),
`object_ids` (G,) and `contacts` (G, 2, 3) (the two contact points; NaN when a backend does not report
them). Operations: indexing, concatenation, sorting, NMS, rigid transforms and poses (xyz + quaternion xyzw).
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

_SCALAR_FIELDS = ("scores", "grasp_scores", "affordances", "widths", "heights", "depths")

# A parallel-jaw grasp is unchanged by a half turn about its approach axis (the fingers swap).
_HALF_TURN_X = np.diag([1.0, -1.0, -1.0])


@dataclass
class GraspSet:
    """G grasps as parallel arrays; build with `GraspSet.create` to get validation and defaults."""

    scores: np.ndarray
    grasp_scores: np.ndarray
    affordances: np.ndarray
    widths: np.ndarray
    heights: np.ndarray
    depths: np.ndarray
    rotations: np.ndarray
    translations: np.ndarray
    object_ids: np.ndarray
    contacts: np.ndarray

    @classmethod
    def create(
        cls,
        rotations: np.ndarray,
        translations: np.ndarray,
        widths: np.ndarray,
        heights: np.ndarray | float,
        depths: np.ndarray | float,
        grasp_scores: np.ndarray | None = None,
        affordances: np.ndarray | None = None,
        scores: np.ndarray | None = None,
        object_ids: np.ndarray | int = -1,
        contacts: np.ndarray | None = None,
    ) -> GraspSet:
        """Validated constructor; scalars broadcast, missing scores default to grasp_scores x affordances.

        Args:
            rotations: (G, 3, 3) gripper axes as columns.
            translations: (G, 3) grasp centres.
            widths: (G,) or a scalar, opening in metres.
            heights: (G,) or a scalar, finger extent along z in metres.
            depths: (G,) or a scalar, finger depth past the grasp centre in metres.
            grasp_scores: (G,) confidence in [0, 1]; default 0.
            affordances: (G,) affordance at the grasp in [0, 1]; default 1.
            scores: (G,); default grasp_scores x affordances.
            object_ids: (G,) or a scalar instance id.
            contacts: (G, 2, 3) or None (NaN).
        """
        rotations = np.asarray(rotations, dtype=np.float64)
        translations = np.asarray(translations, dtype=np.float64)
        if rotations.ndim != 3 or rotations.shape[1:] != (3, 3):
            raise ValueError(f"rotations must be (G, 3, 3), got shape {rotations.shape}")
        g = rotations.shape[0]
        if translations.shape != (g, 3):
            raise ValueError(f"translations must be ({g}, 3) to match rotations, got {translations.shape}")

        def per_grasp(name: str, value, default: float) -> np.ndarray:
            arr = np.asarray(default if value is None else value, dtype=np.float64)
            if arr.ndim == 0:
                arr = np.full(g, float(arr))
            if arr.shape != (g,):
                raise ValueError(f"{name} must be ({g},) or a scalar, got shape {arr.shape}")
            return arr

        grasp_scores = per_grasp("grasp_scores", grasp_scores, 0.0)
        affordances = per_grasp("affordances", affordances, 1.0)
        scores = per_grasp("scores", scores, 0.0) if scores is not None else grasp_scores * affordances
        ids = np.asarray(object_ids, dtype=np.int32)
        ids = np.full(g, int(ids), dtype=np.int32) if ids.ndim == 0 else ids
        if ids.shape != (g,):
            raise ValueError(f"object_ids must be ({g},) or a scalar, got shape {ids.shape}")
        if contacts is None:
            contacts = np.full((g, 2, 3), np.nan)
        contacts = np.asarray(contacts, dtype=np.float64)
        if contacts.shape != (g, 2, 3):
            raise ValueError(f"contacts must be ({g}, 2, 3), got shape {contacts.shape}")
        return cls(
            scores=scores,
            grasp_scores=grasp_scores,
            affordances=affordances,
            widths=per_grasp("widths", widths, 0.0),
            heights=per_grasp("heights", heights, 0.0),
            depths=per_grasp("depths", depths, 0.0),
            rotations=rotations,
            translations=translations,
            object_ids=ids,
            contacts=contacts,
        )

    @classmethod
    def empty(cls) -> GraspSet:
        """A set with no grasps."""
        return cls.create(np.zeros((0, 3, 3)), np.zeros((0, 3)), np.zeros(0), 0.0, 0.0)

    def __len__(self) -> int:
        return int(self.rotations.shape[0])

    def __getitem__(self, index) -> GraspSet:
        """Subset by int, slice, index array or boolean mask; always returns a GraspSet."""
        if isinstance(index, int | np.integer):
            index = [int(index)]
        return GraspSet(**{f.name: getattr(self, f.name)[index] for f in fields(self)})

    @staticmethod
    def concatenate(sets: list[GraspSet]) -> GraspSet:
        """Stack several sets into one (in the given order)."""
        if not sets:
            return GraspSet.empty()
        return GraspSet(**{f.name: np.concatenate([getattr(s, f.name) for s in sets]) for f in fields(GraspSet)})

    def sort_by_score(self, descending: bool = True) -> GraspSet:
        """Sorted copy by `scores` (stable, so equal scores keep their order)."""
        order = np.argsort(-self.scores if descending else self.scores, kind="stable")
        return self[order]

    def nms(self, translation_thresh: float = 0.02, rotation_thresh_deg: float = 30.0) -> GraspSet:
        """Greedy non-maximum suppression: best score first, drop grasps close in position AND orientation.

        Two grasps are duplicates when their centres are closer than `translation_thresh` metres and their
        rotations differ by less than `rotation_thresh_deg` (geodesic angle, with the half turn about the
        approach axis counted as the same grasp). Returns the survivors sorted by score.
        """
        if translation_thresh < 0 or rotation_thresh_deg < 0:
            raise ValueError("nms thresholds must be >= 0")
        ordered = self.sort_by_score()
        n = len(ordered)
        if n <= 1:
            return ordered
        t = ordered.translations
        r = ordered.rotations
        cos_thresh = np.cos(np.deg2rad(rotation_thresh_deg))
        suppressed = np.zeros(n, dtype=bool)
        keep = []
        for i in range(n):  # loop over survivors only; each step is one vectorised comparison
            if suppressed[i]:
                continue
            keep.append(i)
            rest = np.arange(i + 1, n)
            rest = rest[~suppressed[rest]]
            if rest.size == 0:
                break
            close = np.linalg.norm(t[rest] - t[i], axis=1) < translation_thresh
            # cos of the geodesic angle = (trace(Ri^T Rj) - 1) / 2; the flipped grasp has trace with y, z negated.
            prod = np.einsum("ab,nab->nb", r[i], r[rest])  # diagonal of Ri^T Rj, per axis
            cos_same = (prod.sum(axis=1) - 1) / 2
            cos_flip = (prod[:, 0] - prod[:, 1] - prod[:, 2] - 1) / 2
            similar = np.maximum(cos_same, cos_flip) > cos_thresh
            suppressed[rest[close & similar]] = True
        return ordered[np.asarray(keep)]

    def transformed(self, rotation: np.ndarray, translation: np.ndarray) -> GraspSet:
        """Grasps in another frame: p' = rotation @ p + translation (rotation (3, 3), translation (3,))."""
        rot = np.asarray(rotation, dtype=np.float64)
        trans = np.asarray(translation, dtype=np.float64).reshape(3)
        if rot.shape != (3, 3) or not np.allclose(rot @ rot.T, np.eye(3), atol=1e-6) or np.linalg.det(rot) < 0:
            raise ValueError("rotation must be a proper 3x3 rotation matrix")
        out = self[np.arange(len(self))]
        out.rotations = np.einsum("ab,nbc->nac", rot, self.rotations)
        out.translations = self.translations @ rot.T + trans
        out.contacts = self.contacts @ rot.T + trans
        return out

    def quaternions(self) -> np.ndarray:
        """(G, 4) unit quaternions (x, y, z, w) of the rotations, w >= 0."""
        return rotation_to_quaternion(self.rotations)

    def to_poses(self) -> np.ndarray:
        """(G, 7) poses: position x, y, z then quaternion x, y, z, w."""
        return np.concatenate([self.translations, self.quaternions()], axis=1)


def rotation_to_quaternion(rotations: np.ndarray) -> np.ndarray:
    """(G, 3, 3) rotation matrices -> (G, 4) quaternions (x, y, z, w) with w >= 0 (Shepperd's method)."""
    r = np.asarray(rotations, dtype=np.float64).reshape(-1, 3, 3)
    trace = np.trace(r, axis1=1, axis2=2)
    diag = np.stack([r[:, 0, 0], r[:, 1, 1], r[:, 2, 2]], axis=1)
    # Pick the numerically largest of 4w^2, 4x^2, 4y^2, 4z^2 per matrix to divide by.
    cand = np.stack([trace, *(2 * diag.T - trace)], axis=1)  # 4w^2-1, 4x^2-1, ... up to a constant
    best = np.argmax(cand, axis=1)
    q = np.zeros((r.shape[0], 4))
    m = best == 0
    s = np.sqrt(np.maximum(1 + trace[m], 1e-12)) * 2
    q[m] = np.stack(
        [(r[m, 2, 1] - r[m, 1, 2]) / s, (r[m, 0, 2] - r[m, 2, 0]) / s, (r[m, 1, 0] - r[m, 0, 1]) / s, s / 4], axis=1
    )
    for axis in range(3):
        m = best == axis + 1
        i, j, k = axis, (axis + 1) % 3, (axis + 2) % 3
        s = np.sqrt(np.maximum(1 + r[m, i, i] - r[m, j, j] - r[m, k, k], 1e-12)) * 2
        vals = np.zeros((int(m.sum()), 4))
        vals[:, i] = s / 4
        vals[:, j] = (r[m, j, i] + r[m, i, j]) / s
        vals[:, k] = (r[m, k, i] + r[m, i, k]) / s
        vals[:, 3] = (r[m, k, j] - r[m, j, k]) / s
        q[m] = vals
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    q[q[:, 3] < 0] *= -1
    return q


def quaternion_to_rotation(quaternions: np.ndarray) -> np.ndarray:
    """(G, 4) quaternions (x, y, z, w), normalised here -> (G, 3, 3) rotation matrices."""
    q = np.asarray(quaternions, dtype=np.float64).reshape(-1, 4)
    norm = np.linalg.norm(q, axis=1, keepdims=True)
    if np.any(~np.isfinite(norm)) or np.any(norm < 1e-9):
        raise ValueError("quaternions must be finite and non-zero")
    x, y, z, w = (q / norm).T
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], axis=1),
            np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], axis=1),
            np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], axis=1),
        ],
        axis=1,
    )
