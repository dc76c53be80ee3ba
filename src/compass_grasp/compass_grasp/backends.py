"""The grasp-backend interface plan_grasps calls, and the backends behind it (chosen by name, built once).

plan_grasps hands a backend the target's points, the collision model and the affordance and gets back
collision-free grasps with confidence in `grasp_scores`. What differs between backends is declared, not
tested by type: whether it uses the completion walls plan_grasps can add for single views
(`uses_completion`), and whether the affordances it returns are already measured between the fingers
(`measures_affordance`; otherwise plan_grasps measures them).
"""

from __future__ import annotations

from dataclasses import replace
from typing import Protocol

import numpy as np

from compass_grasp.antipodal import AntipodalConfig, AntipodalSampler
from compass_grasp.anygrasp_backend import AnyGraspBackend
from compass_grasp.collision import SceneModel
from compass_grasp.grasp_set import GraspSet
from compass_grasp.gripper import GripperConfig


class GraspBackend(Protocol):
    """A grasp candidate generator (antipodal sampling, the AnyGrasp SDK, ...)."""

    #: plan_grasps adds completion walls (known_normals, lone) only for a backend that uses them.
    uses_completion: bool
    #: True when the returned `affordances` are measured on the target points between the fingers.
    measures_affordance: bool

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
        """Collision-free grasps on the target and a stats dict.

        Args:
            target_points: (M, 3) target points (scene.target_points).
            scene: the collision model (target + obstacles + optional support plane).
            target_affordance: (M,) affordance in [0, 1] of the target points.
            object_id: instance id written into the grasps.
            known_normals: (M, 3) outward normals of completion walls, NaN elsewhere (uses_completion only).
            lone: (M,) bool, walls that may pair only with a seen point (uses_completion only).
            colors: (M + K, 3) colours of scene.target_points then scene.obstacle_points, or None.

        Returns:
            (grasps, stats); stats may hold "candidates" or "sdk_grasps" (how many were tried),
            "rejected" (collision counts by cause) and "pair_funnel" for the no-grasp reason.
        """
        ...


class AntipodalBackend:
    """The default backend: antipodal sampling (compass_grasp.antipodal), no weights.

    When the affordance-biased round finds no free grasp, one more round draws anchors over the whole
    object: a sharp heat map puts most anchors where the fingers may not fit (a jar's rim, a kettle's
    spout). Ranking still weighs affordance, and min_grasp_affordance still applies.
    """

    uses_completion = True
    measures_affordance = True  # on the points its collision check found between the fingers

    def __init__(self, config: AntipodalConfig | None = None, gripper: GripperConfig | None = None):
        self.sampler = AntipodalSampler(config, gripper)

    @property
    def config(self) -> AntipodalConfig:
        """The sampler's settings."""
        return self.sampler.config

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
        """Antipodal grasps (GraspBackend.sample; `colors` are not used); stats as SamplerStats fields."""
        grasps, stats = self.sampler.sample(target_points, scene, target_affordance, object_id, known_normals, lone)
        out = dict(vars(stats))
        if len(grasps) == 0 and self.config.affordance_bias > 0:
            uniform = AntipodalSampler(replace(self.config, affordance_bias=0.0), self.sampler.gripper)
            grasps, retry = uniform.sample(target_points, scene, target_affordance, object_id, known_normals, lone)
            out = {**vars(retry), "biased_round": out}
        return grasps, out

    def __repr__(self) -> str:
        return f"AntipodalBackend({self.config!r}, {self.sampler.gripper!r})"


def _antipodal(config) -> GraspBackend:
    return AntipodalBackend(config.antipodal, config.gripper)


def _anygrasp(config) -> GraspBackend:
    return AnyGraspBackend(config.anygrasp, config.gripper)


#: Backend name (GraspConfig.backend) -> factory taking the GraspConfig.
FACTORIES = {"antipodal": _antipodal, "anygrasp": _anygrasp}
