"""The whole stack on one frame, without ROS: perception -> CompassNet -> grasp (the nodes' core code).

Settings come from the same parameter file the nodes read (config/stack.yaml: sections perception_node,
compassnet_node, grasp_node), so a frame processed offline and the same frame replayed into the nodes
go through the same configuration and the same code.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, fields
from pathlib import Path

import numpy as np
import yaml
from compass_common.camera import Intrinsics
from compass_grasp.config import config_from_flat, config_to_flat
from compass_grasp.planner import GraspConfig, GraspDecision, make_backend, plan_grasps
from compass_perception.affordance import AffordanceConfig, AffordanceResult, AffordanceStage, ObjectInput
from compass_perception.perception import (
    Perceiver,
    PerceptionConfig,
    PerceptionResult,
    empty_result_warning,
    flatten_node_yaml,
)


@dataclass(frozen=True)
class PipelineConfig:
    """The three stages' settings."""

    perception: PerceptionConfig = field(default_factory=PerceptionConfig)
    affordance: AffordanceConfig = field(default_factory=AffordanceConfig)
    grasp: GraspConfig = field(default_factory=GraspConfig)

    @classmethod
    def from_params_file(cls, path: str | Path | None) -> PipelineConfig:
        """Read a stack parameter file (sections perception_node, compassnet_node, grasp_node; each optional)."""
        if path is None:
            return cls()
        doc = yaml.safe_load(Path(path).read_text()) or {}
        perception = PerceptionConfig()
        if "perception_node" in doc:
            perception = PerceptionConfig.from_flat(flatten_node_yaml(doc, "perception_node", perception_only=True))
        affordance = AffordanceConfig()
        if "compassnet_node" in doc:
            known = {f.name for f in fields(AffordanceConfig)}
            flat = flatten_node_yaml(doc, "compassnet_node")
            values = {k: v for k, v in flat.items() if k in known}
            if "up_vector" in values:
                values["up_vector"] = tuple(values["up_vector"])
            affordance = AffordanceConfig(**values)
        grasp = GraspConfig()
        if "grasp_node" in doc:
            known = set(config_to_flat())
            grasp = config_from_flat({k: v for k, v in flatten_node_yaml(doc, "grasp_node").items() if k in known})
        return cls(perception, affordance, grasp)


@dataclass
class PipelineResult:
    """Everything one frame produced; status is "ok", "no_target" or "no_grasp"."""

    status: str
    reason: str
    perception: PerceptionResult
    affordance: AffordanceResult
    decision: GraspDecision | None
    timings_ms: dict[str, float]


class Pipeline:
    """Loads every model once; `run` processes one frame for one intent."""

    def __init__(self, config: PipelineConfig | None = None, affordance_stage: AffordanceStage | None = None):
        self.config = config or PipelineConfig()
        self.perceiver = Perceiver(self.config.perception)
        self.affordance = affordance_stage or AffordanceStage(self.config.affordance)
        self.grasp_backend = make_backend(self.config.grasp)

    def run(self, rgb: np.ndarray, depth_m: np.ndarray | None, intrinsics: Intrinsics, intent: str) -> PipelineResult:
        """Rgb (H, W, 3) uint8, depth_m (H, W) float32 metres or None -> PipelineResult."""
        if not isinstance(intent, str) or not intent.strip():
            raise ValueError("intent must be a non-empty string")
        perceived = self.perceiver.process(rgb, depth_m, intrinsics)
        timings = {f"perception.{k}": v for k, v in perceived.timings.items()}
        objects = [ObjectInput(o.instance_id, o.label, o.points) for o in perceived.objects]
        t0 = time.perf_counter()
        aff = self.affordance.run(objects, intent, perceived.scene_points)
        timings["compassnet"] = (time.perf_counter() - t0) * 1e3
        if not aff.instance_ids:
            why = empty_result_warning(perceived, self.perceiver) or "no object was segmented in the frame"
            return PipelineResult("no_target", why, perceived, aff, None, timings)
        t0 = time.perf_counter()
        decision = plan_grasps(aff.points, aff.affordance, aff.instance, aff.target_instance,
                               perceived.scene_points, self.config.grasp, backend=self.grasp_backend)
        timings["grasp"] = (time.perf_counter() - t0) * 1e3
        return PipelineResult(decision.status, decision.reason, perceived, aff, decision, timings)
