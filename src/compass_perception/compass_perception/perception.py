"""The perception pipeline: colour (+ depth) frame -> per-object camera-frame clouds (ROS-free core).

Stages, each timed: depth (sensor check or Depth Anything), segmentation (geometric or Grounded-SAM),
back-projection (mask pixels with valid depth -> points, outlier filter), sampling (a seeded uniform subset
of points_per_object: the way CompassNet's training draws an object's points from its camera view, so the
model sees the density it learned on), scene (workspace crop + voxel down-sampling for collision checks).
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field

import numpy as np
from compass_common.camera import Intrinsics

from compass_perception.backproject import (
    OutlierFilter,
    backproject_image,
    mask_to_cloud,
    uniform_subset,
    voxel_downsample,
)
from compass_perception.depth.base import DepthSource
from compass_perception.depth.depth_anything import DepthAnythingSettings
from compass_perception.segmentation.base import Segmenter, mask_bbox
from compass_perception.segmentation.geometric import GeometricConfig, Workspace
from compass_perception.segmentation.grounded_sam import GroundedSamConfig

SEGMENTERS = ("geometric", "grounded_sam")
DEPTH_SOURCES = ("sensor", "depth_anything")
STAGES = ("depth", "segmentation", "backprojection", "sampling", "scene")


@dataclass(frozen=True)
class PerceptionConfig:
    """Everything the Perceiver needs; nested sections map to dotted node parameters ("geometric.x")."""

    segmenter: str = "geometric"
    depth_source: str = "sensor"
    points_per_object: int = 2048
    # The outlier filter runs on at most this many points per object (a seeded random subset).
    max_object_candidates: int = 4096
    # Objects with fewer points left after filtering are dropped.
    min_object_points: int = 30
    # Scene cloud: every scene_pixel_stride-th pixel inside the workspace, one point per voxel.
    scene_pixel_stride: int = 4
    scene_voxel_size: float = 0.01
    seed: int = 0
    workspace: Workspace = field(default_factory=Workspace)
    outliers: OutlierFilter = field(default_factory=OutlierFilter)
    geometric: GeometricConfig = field(default_factory=GeometricConfig)
    grounded_sam: GroundedSamConfig = field(default_factory=GroundedSamConfig)
    depth_anything: DepthAnythingSettings = field(default_factory=DepthAnythingSettings)

    def __post_init__(self) -> None:
        if self.segmenter not in SEGMENTERS:
            raise ValueError(f"segmenter must be one of {SEGMENTERS}, got {self.segmenter!r}")
        if self.depth_source not in DEPTH_SOURCES:
            raise ValueError(f"depth_source must be one of {DEPTH_SOURCES}, got {self.depth_source!r}")
        if self.points_per_object < 1:
            raise ValueError(f"points_per_object must be >= 1, got {self.points_per_object}")
        if self.max_object_candidates < self.points_per_object:
            raise ValueError(f"max_object_candidates ({self.max_object_candidates}) must be >= "
                             f"points_per_object ({self.points_per_object})")
        if self.min_object_points < 1:
            raise ValueError(f"min_object_points must be >= 1, got {self.min_object_points}")
        if self.scene_pixel_stride < 1:
            raise ValueError(f"scene_pixel_stride must be >= 1, got {self.scene_pixel_stride}")
        if not self.scene_voxel_size > 0:
            raise ValueError(f"scene_voxel_size must be > 0, got {self.scene_voxel_size}")

    def flat(self) -> dict[str, object]:
        """Dotted-name view {"segmenter": ..., "geometric.pixel_stride": ...}; tuples become lists."""
        out: dict[str, object] = {}
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if dataclasses.is_dataclass(value):
                for sub in dataclasses.fields(value):
                    item = getattr(value, sub.name)
                    out[f"{f.name}.{sub.name}"] = list(item) if isinstance(item, tuple) else item
            else:
                out[f.name] = value
        return out

    @classmethod
    def from_flat(cls, params: dict[str, object]) -> PerceptionConfig:
        """Build from dotted names (unknown names are a ValueError); missing names keep their defaults."""
        sections = {f.name: f for f in dataclasses.fields(cls)}
        top: dict[str, object] = {}
        nested: dict[str, dict[str, object]] = {}
        for name, value in params.items():
            head, _, tail = name.partition(".")
            if head not in sections:
                raise ValueError(f"unknown perception parameter '{name}'")
            if tail:
                section_type = type(getattr(cls(), head))
                known = {f.name: f for f in dataclasses.fields(section_type)}
                if tail not in known:
                    raise ValueError(f"unknown perception parameter '{name}'")
                default = getattr(section_type(), tail)
                nested.setdefault(head, {})[tail] = tuple(value) if isinstance(default, tuple) else value
            else:
                top[name] = value
        defaults = cls()
        for head, values in nested.items():
            top[head] = dataclasses.replace(getattr(defaults, head), **values)
        return cls(**top)


@dataclass
class DetectedObject:
    """One object of a frame: box (u0, v0, u1, v1) exclusive, mask (H, W), points (M, 3) m, colors (M, 3)."""

    instance_id: int
    label: str
    score: float
    bbox: tuple[int, int, int, int]
    mask: np.ndarray
    points: np.ndarray
    colors: np.ndarray
    n_mask_pixels: int

    @property
    def centroid(self) -> np.ndarray:
        """Mean of the points (3,), metres, camera frame."""
        return self.points.mean(axis=0)


@dataclass
class PerceptionResult:
    """Objects of one frame, the down-sampled scene cloud (S, 3) and per-stage timings in ms."""

    objects: list[DetectedObject]
    scene_points: np.ndarray
    timings: dict[str, float]
    depth_m: np.ndarray | None = None


def make_segmenter(config: PerceptionConfig) -> Segmenter:
    """The configured segmentation backend (learned ones load their weights here)."""
    if config.segmenter == "geometric":
        from compass_perception.segmentation.geometric import GeometricSegmenter

        return GeometricSegmenter(config.geometric, config.workspace)
    from compass_perception.segmentation.grounded_sam import GroundedSamSegmenter

    return GroundedSamSegmenter(config.grounded_sam)


def make_depth_source(config: PerceptionConfig) -> DepthSource:
    """The configured depth source (Depth Anything loads its weights here)."""
    if config.depth_source == "sensor":
        from compass_perception.depth.sensor import SensorDepth

        return SensorDepth()
    from compass_perception.depth.depth_anything import DepthAnythingDepth

    return DepthAnythingDepth(config.depth_anything)


def check_rgb(rgb: np.ndarray) -> np.ndarray:
    """Raise ValueError unless rgb is a non-empty (H, W, 3) uint8 image."""
    rgb = np.asarray(rgb)
    if rgb.size == 0:
        raise ValueError(f"empty colour frame (shape {rgb.shape})")
    if rgb.ndim != 3 or rgb.shape[2] != 3 or rgb.dtype != np.uint8:
        raise ValueError(f"colour frame must be (H, W, 3) uint8 RGB, got shape {rgb.shape} dtype {rgb.dtype}")
    return rgb


class Perceiver:
    """Runs depth -> segmentation -> back-projection -> sampling on one frame at a time.

    Construction loads the learned models (MissingWeightsError when they are not on disk).
    """

    def __init__(self, config: PerceptionConfig | None = None) -> None:
        self.config = config or PerceptionConfig()
        self.depth_source = make_depth_source(self.config)
        self.segmenter = make_segmenter(self.config)

    def process(self, rgb: np.ndarray, depth_m: np.ndarray | None, intrinsics: Intrinsics) -> PerceptionResult:
        """Objects in rgb (H, W, 3) uint8 with depth_m (H, W) float32 metres (NaN invalid) or None."""
        cfg = self.config
        rng = np.random.default_rng(cfg.seed)
        timings = {f"{stage}_ms": 0.0 for stage in STAGES}
        start = clock = time.perf_counter()

        def lap(stage: str) -> None:
            nonlocal clock
            now = time.perf_counter()
            timings[f"{stage}_ms"] += (now - clock) * 1e3
            clock = now

        rgb = check_rgb(rgb)
        intrinsics.check_image(rgb.shape[0], rgb.shape[1], "colour image")
        depth = self.depth_source.estimate(rgb, depth_m, intrinsics)
        lap("depth")
        masks = self.segmenter.segment(rgb, depth, intrinsics)
        lap("segmentation")
        objects: list[DetectedObject] = []
        for seg in masks:
            points, colors, n_pixels = mask_to_cloud(seg.mask, depth, rgb, intrinsics,
                                                     cfg.max_object_candidates, rng)
            keep = cfg.outliers.inliers(points)
            points, colors = points[keep], colors[keep]
            lap("backprojection")
            if points.shape[0] < cfg.min_object_points:
                continue
            chosen = uniform_subset(points.shape[0], cfg.points_per_object, rng)
            lap("sampling")
            objects.append(DetectedObject(
                instance_id=len(objects), label=seg.label, score=float(seg.score), bbox=mask_bbox(seg.mask),
                mask=seg.mask, points=points[chosen], colors=colors[chosen], n_mask_pixels=int(n_pixels),
            ))
        grid = backproject_image(depth, intrinsics, cfg.scene_pixel_stride)
        scene = voxel_downsample(grid[cfg.workspace.contains(grid)], cfg.scene_voxel_size)
        lap("scene")
        timings["total_ms"] = (time.perf_counter() - start) * 1e3
        return PerceptionResult(objects=objects, scene_points=scene, timings=timings, depth_m=depth)


def flatten_node_yaml(doc: dict, node_name: str = "perception_node", perception_only: bool = False) -> dict:
    """Dotted parameters from a ROS parameter file ``{node_name: {ros__parameters: {...}}}``.

    Nested mappings become dotted names ("geometric: {cluster_eps: ..}" -> "geometric.cluster_eps"), as
    ROS 2 does. With perception_only, keeps only names PerceptionConfig knows (drops node settings).
    """
    if not isinstance(doc, dict):
        raise ValueError("a parameter file must be a mapping {node_name: {ros__parameters: {...}}}")
    section = doc.get(node_name, doc.get("/**"))
    if not isinstance(section, dict) or not isinstance(section.get("ros__parameters"), dict):
        raise ValueError(f"parameter file has no '{node_name}: ros__parameters:' section")
    flat: dict[str, object] = {}

    def walk(prefix: str, value: object) -> None:
        if isinstance(value, dict):
            for key, item in value.items():
                walk(f"{prefix}.{key}" if prefix else str(key), item)
        else:
            flat[prefix] = value

    walk("", section["ros__parameters"])
    if perception_only:
        known = {f.name for f in dataclasses.fields(PerceptionConfig)}
        flat = {k: v for k, v in flat.items() if k.partition(".")[0] in known}
    return flat


def empty_result_warning(result: PerceptionResult, perceiver: Perceiver) -> str | None:
    """Why no object came out, in one line, or None when some did."""
    if result.objects:
        return None
    depth = result.depth_m
    median = float(np.nanmedian(depth)) if depth is not None and np.isfinite(depth).any() else float("nan")
    seg = perceiver.segmenter
    plane = getattr(seg, "last_plane", None)
    where = ("no support plane was found" if plane is None else
             f"the support plane is {abs(float(plane[3])):.3f} m from the camera"
             + ("" if getattr(seg, "last_upright", True) else
                " and none of the planes faces up (geometric.up_hint, geometric.max_tilt_deg)"))
    box = getattr(seg, "workspace", None)
    reach = f" (workspace z {box.z_min:g}-{box.z_max:g} m)" if box is not None else ""
    return (f"no object was segmented: median valid depth {median:.3f} m, {where}, {len(result.scene_points)} scene "
            f"points in the workspace{reach}; check the depth scale, the camera-frame box workspace.* and the table "
            "box geometric.box_*, and geometric.plane_distance")
