"""Optional backend: the licensed AnyGrasp SDK (`gsnet` module) behind the GraspBackend interface.

The SDK is not redistributable and is never imported unless this backend is chosen. It is driven through
its documented API: `AnyGrasp(cfgs)` with cfgs.checkpoint_path / max_gripper_width / gripper_height /
top_down_grasp / debug, `load_net()`, and `get_grasp(points, colors, lims=[xmin, xmax, ymin, ymax,
zmin, zmax], ...)` on camera-frame float32 points and float32 colours in [0, 1], returning a graspnetAPI
GraspGroup (translations, rotation_matrices, widths, heights, depths, scores, object_ids), or a
(GraspGroup, cloud) pair. Region steering: the workspace limits are set to the target object's box plus
a margin (supported by every SDK version); a per-point affordance mask is passed only when
`steering_argument` names a keyword the installed get_grasp accepts. The grasps are then kept only where
target points lie between the fingers, and re-checked with the project's own collision model.
"""

from __future__ import annotations

import importlib
import inspect
import math
from dataclasses import dataclass
from pathlib import Path
from types import SimpleNamespace

import numpy as np

from compass_grasp.collision import SceneModel
from compass_grasp.grasp_set import GraspSet
from compass_grasp.gripper import GripperConfig
from compass_grasp.ranking import affordance_at_grasps

SDK_HELP = (
    "the AnyGrasp SDK is licensed and not redistributable: request a licence and the gsnet module, licence "
    "files and checkpoint as described at https://github.com/graspnet/anygrasp_sdk, put gsnet.so on "
    "PYTHONPATH, or use backend 'antipodal' (the default, needs no weights)"
)


class AnyGraspUnavailable(RuntimeError):
    """The SDK cannot be imported or its checkpoint is missing; the message says how to get it."""


@dataclass(frozen=True)
class AnyGraspConfig:
    """Settings passed to the SDK and used around it.

    checkpoint_path: the SDK's detection checkpoint (local file).
    max_gripper_width: opening limit given to the SDK (it accepts at most 0.1 m).
    gripper_height: the SDK's gripper height parameter (metres).
    top_down_grasp: ask the SDK for top-down grasps only.
    workspace_margin: metres added around the target's bounding box for the SDK's `lims`.
    apply_object_mask, dense_grasp, collision_detection: get_grasp flags of SDK versions that have them.
    steering_argument: name of a get_grasp keyword taking a per-point bool mask of the affordance region,
        for SDK builds that support it; empty = steer by workspace limits only.
    recheck_collisions: also run the project's collision model (scene + support plane) on the SDK's grasps.
    """

    checkpoint_path: str = ""
    max_gripper_width: float = 0.08
    gripper_height: float = 0.03
    top_down_grasp: bool = False
    workspace_margin: float = 0.1
    apply_object_mask: bool = True
    dense_grasp: bool = False
    collision_detection: bool = True
    steering_argument: str = ""
    recheck_collisions: bool = True

    def __post_init__(self) -> None:
        if not 0 < self.max_gripper_width <= 0.1:
            raise ValueError(f"AnyGraspConfig.max_gripper_width must be in (0, 0.1] m, got {self.max_gripper_width}")
        if not (math.isfinite(self.gripper_height) and self.gripper_height > 0):
            raise ValueError(f"AnyGraspConfig.gripper_height must be > 0, got {self.gripper_height}")
        if not self.workspace_margin >= 0:
            raise ValueError(f"AnyGraspConfig.workspace_margin must be >= 0, got {self.workspace_margin}")


def _field(group, *names: str) -> np.ndarray:
    for name in names:
        if hasattr(group, name):
            return np.asarray(getattr(group, name))
    raise AnyGraspUnavailable(f"the SDK's grasp group has none of the attributes {names}")


class AnyGraspBackend:
    """Runs the AnyGrasp SDK on the scene and returns its grasps on the target as a GraspSet (a GraspBackend)."""

    uses_completion = False  # the SDK sees the camera's points only
    measures_affordance = False  # plan_grasps measures the affordance between the fingers

    def __init__(self, config: AnyGraspConfig, gripper: GripperConfig | None = None):
        """Import `gsnet`, build the detector and load its weights; AnyGraspUnavailable says what is missing."""
        self.config = config
        self.gripper = gripper or GripperConfig()
        checkpoint = Path(config.checkpoint_path).expanduser()
        if not config.checkpoint_path or not checkpoint.is_file():
            raise AnyGraspUnavailable(f"AnyGrasp checkpoint not found at {str(checkpoint)!r}; {SDK_HELP}")
        try:
            gsnet = importlib.import_module("gsnet")
        except ImportError as exc:
            raise AnyGraspUnavailable(f"cannot import the AnyGrasp module 'gsnet' ({exc}); {SDK_HELP}") from exc
        cfgs = SimpleNamespace(
            checkpoint_path=str(checkpoint),
            max_gripper_width=float(config.max_gripper_width),
            gripper_height=float(config.gripper_height),
            top_down_grasp=bool(config.top_down_grasp),
            debug=False,
        )
        self._detector = gsnet.AnyGrasp(cfgs)
        self._detector.load_net()
        params = inspect.signature(self._detector.get_grasp).parameters
        self._accepts = set(params)
        self._accepts_any = any(p.kind is inspect.Parameter.VAR_KEYWORD for p in params.values())

    def _accepts_kw(self, name: str) -> bool:
        return self._accepts_any or name in self._accepts

    def sample(
        self,
        target_points: np.ndarray,
        scene: SceneModel,
        target_affordance: np.ndarray | None = None,
        object_id: int = -1,
        *,
        known_normals: np.ndarray | None = None,
        lone: np.ndarray | None = None,
        colors: np.ndarray | None = None,
    ) -> tuple[GraspSet, dict]:
        """SDK grasps with target points between the fingers, confidence = the SDK's score clipped to [0, 1].

        Args:
            target_points: (M, 3) target points (camera frame); the SDK sees target + obstacles.
            scene: the collision model (its target and obstacle points form the SDK's input cloud).
            target_affordance: (M,) affordance, for the optional steering mask.
            object_id: instance id written into the grasps.
            known_normals: completion walls' normals; not used (uses_completion is False).
            lone: completion walls' pairing flags; not used.
            colors: (M + K, 3) colours of scene.target_points then scene.obstacle_points, uint8 or [0, 1]
                floats; grey when None.
        """
        cfg = self.config
        points = np.concatenate([scene.target_points, scene.obstacle_points]).astype(np.float32)
        if colors is None:
            rgb = np.full(points.shape, 0.5, dtype=np.float32)
        else:
            rgb = np.asarray(colors)
            if rgb.shape != points.shape:
                raise ValueError(f"colors must be {points.shape} (target then obstacle points), got {rgb.shape}")
            rgb = (rgb / 255.0 if rgb.dtype == np.uint8 else rgb).astype(np.float32)
        lo = target_points.min(axis=0) - cfg.workspace_margin
        hi = target_points.max(axis=0) + cfg.workspace_margin
        lims = [float(lo[0]), float(hi[0]), float(lo[1]), float(hi[1]), float(lo[2]), float(hi[2])]
        kwargs = {}
        for name in ("apply_object_mask", "dense_grasp", "collision_detection"):
            if self._accepts_kw(name):
                kwargs[name] = bool(getattr(cfg, name))
        stats = {"steered": False}
        if cfg.steering_argument and target_affordance is not None and self._accepts_kw(cfg.steering_argument):
            mask = np.zeros(points.shape[0], dtype=bool)
            peak = float(np.max(target_affordance)) if len(target_affordance) else 0.0
            mask[: len(target_points)] = target_affordance >= 0.5 * peak
            kwargs[cfg.steering_argument] = mask
            stats["steered"] = True
        result = self._detector.get_grasp(points, rgb, lims=lims, **kwargs)
        group = result[0] if isinstance(result, tuple) else result
        if group is None or len(group) == 0:
            stats.update(sdk_grasps=0, on_target=0, collision_free=0)
            return GraspSet.empty(), stats
        grasps = GraspSet.create(
            rotations=_field(group, "rotation_matrices", "rotations").reshape(-1, 3, 3),
            translations=_field(group, "translations").reshape(-1, 3),
            widths=_field(group, "widths").reshape(-1),
            heights=_field(group, "heights").reshape(-1),
            depths=_field(group, "depths").reshape(-1),
            grasp_scores=np.clip(_field(group, "scores").reshape(-1), 0.0, 1.0),
            affordances=1.0,
            object_ids=object_id,
        )
        stats["sdk_grasps"] = len(grasps)
        _, between = affordance_at_grasps(
            grasps, scene.target_points, np.zeros(len(scene.target_points)), self.gripper, scene.target_tree
        )
        grasps = grasps[np.flatnonzero(between > 0)]
        stats["on_target"] = len(grasps)
        if cfg.recheck_collisions and len(grasps):
            report = scene.check(grasps.rotations, grasps.translations, grasps.widths, grasps.depths, self.gripper)
            stats["rejected"] = report.counts()
            grasps = grasps[np.flatnonzero(report.free)]
        stats["collision_free"] = len(grasps)
        return grasps, stats
