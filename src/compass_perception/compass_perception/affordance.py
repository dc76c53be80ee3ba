"""The CompassNet stage of the stack (ROS-free): object clouds + intent -> per-point affordance and a target.

Shared by compassnet_node and the offline pipeline: cleans the clouds (non-finite points, tiny objects),
gravity-aligns them (compass_perception.gravity), runs CompassPredictor and decides the target instance
or abstention with the stage's threshold.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from compass_perception.gravity import LEVEL_CAMERA_UP, gravity_align, rotation_to_z

GRAVITY_MODES = ("scene_plane", "fixed", "none")


@dataclass(frozen=True)
class AffordanceConfig:
    """Settings of the stage. abstain_threshold < 0 means the checkpoint's own threshold."""

    checkpoint: str = ""
    text_encoder_path: str = ""  # text encoder dir of a text.kind=hf checkpoint; "" = its recorded path
    device: str = "cpu"
    abstain_threshold: float = -1.0
    gravity_alignment: str = "scene_plane"
    up_vector: tuple[float, float, float] = LEVEL_CAMERA_UP
    min_object_points: int = 10

    def __post_init__(self) -> None:
        if self.gravity_alignment not in GRAVITY_MODES:
            raise ValueError(f"gravity_alignment must be one of {GRAVITY_MODES}, got {self.gravity_alignment!r}")
        up = np.asarray(self.up_vector, dtype=np.float64)
        if up.shape != (3,) or not np.isfinite(up).all() or np.linalg.norm(up) < 1e-6:
            raise ValueError(f"up_vector must be 3 finite numbers, not all zero; got {self.up_vector!r}")
        if not -1.0 <= self.abstain_threshold <= 1.0:
            raise ValueError(f"abstain_threshold must be in [-1, 1], got {self.abstain_threshold}")
        if self.min_object_points < 1:
            raise ValueError(f"min_object_points must be >= 1, got {self.min_object_points}")


@dataclass
class ObjectInput:
    """One object handed to the stage: its instance id, label and (M, 3) camera-frame points."""

    instance_id: int
    label: str
    points: np.ndarray


@dataclass
class AffordanceResult:
    """Per-point output in the camera frame plus the decision.

    points (N, 3), affordance (N,), instance (N,) hold only the objects that were used; instance_ids,
    instance_scores, labels are per used object; target_instance is -1 when abstaining.
    """

    points: np.ndarray
    affordance: np.ndarray
    instance: np.ndarray
    instance_ids: list[int]
    instance_scores: list[float]
    labels: list[str]
    target_instance: int
    max_affordance: float
    threshold: float
    infer_ms: float = 0.0
    dropped_points: int = 0
    ignored: list[str] = field(default_factory=list)

    @property
    def target_label(self) -> str:
        """Label of the target, empty when abstaining."""
        return self.labels[self.instance_ids.index(self.target_instance)] if self.target_instance >= 0 else ""


class AffordanceStage:
    """Loads CompassNet once; `run` answers one frame and one intent."""

    def __init__(self, config: AffordanceConfig, predictor=None):
        from compass_perception.model.predictor import CompassPredictor

        self.config = config
        self.predictor = predictor or CompassPredictor.from_checkpoint(config.checkpoint or None, config.device,
                                                                           config.text_encoder_path or None)
        model_threshold = float(self.predictor.config.head.abstain_threshold)
        self.threshold = config.abstain_threshold if config.abstain_threshold >= 0 else model_threshold

    def _aligned(self, points: np.ndarray, scene_points: np.ndarray | None) -> np.ndarray:
        c = self.config
        if c.gravity_alignment == "none":
            return points
        if c.gravity_alignment == "fixed":
            return (points.astype(np.float64) @ rotation_to_z(np.array(c.up_vector)).T).astype(np.float32)
        return gravity_align(points, scene_points, c.up_vector)[0]

    def run(self, objects: list[ObjectInput], intent: str, scene_points: np.ndarray | None = None) -> AffordanceResult:
        """Affordance of every usable object for `intent` (ValueError for an empty intent)."""
        if not isinstance(intent, str) or not intent.strip():
            raise ValueError("intent must be a non-empty string")
        clouds, ids, labels, ignored, dropped = [], [], [], [], 0
        for obj in objects:
            pts = np.asarray(obj.points, dtype=np.float32).reshape(-1, 3)
            finite = np.isfinite(pts).all(axis=1)
            dropped += int((~finite).sum())
            pts = pts[finite]
            if len(pts) < self.config.min_object_points:
                ignored.append(f"object {obj.instance_id} ({obj.label}): {len(pts)} finite points "
                               f"< min_object_points {self.config.min_object_points}")
                continue
            clouds.append(pts)
            ids.append(int(obj.instance_id))
            labels.append(obj.label)
        if not clouds:
            empty = np.zeros((0, 3), np.float32)
            return AffordanceResult(empty, np.zeros(0, np.float32), np.zeros(0, np.int64), [], [], [], -1, 0.0,
                                    self.threshold, dropped_points=dropped, ignored=ignored)
        points = np.concatenate(clouds)
        instance = np.concatenate([np.full(len(c), i, np.int64) for c, i in zip(clouds, ids, strict=True)])
        t0 = time.perf_counter()
        pred = self.predictor.predict(self._aligned(points, scene_points), instance, intent.strip())
        infer_ms = (time.perf_counter() - t0) * 1e3
        score_of = dict(zip(pred.instance_ids.tolist(), pred.instance_scores.tolist(), strict=True))
        scores = [float(score_of.get(i, 0.0)) for i in ids]
        target = ids[int(np.argmax(scores))] if pred.max_affordance >= self.threshold else -1
        return AffordanceResult(points, pred.affordance, instance, ids, scores, labels, target,
                                float(pred.max_affordance), self.threshold, infer_ms, dropped, ignored)
