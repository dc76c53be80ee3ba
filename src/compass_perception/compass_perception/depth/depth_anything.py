"""Monocular metric depth from Depth Anything (V2) via transformers, loaded from a local directory only.

torch and transformers are imported when the source is built, so the sensor path never pays for them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from compass_common.camera import Intrinsics

from compass_perception.segmentation.weights import require_model_dir

WEIGHTS_SOURCE = "depth-anything/Depth-Anything-V2-Metric-Indoor-Small-hf"


@dataclass(frozen=True)
class DepthAnythingSettings:
    """Where the metric checkpoint is and how to run it."""

    # Directory written by save_pretrained (config.json, weights, preprocessor_config.json).
    depth_anything_path: str = ""
    # Upper bound of the metric head in metres; 0 keeps the checkpoint's (20 for the indoor models).
    max_depth: float = 0.0
    device: str = "cpu"

    def __post_init__(self) -> None:
        if not (np.isfinite(self.max_depth) and self.max_depth >= 0):
            raise ValueError(f"max_depth must be >= 0 metres (0 = checkpoint's), got {self.max_depth}")


class DepthAnythingDepth:
    """Predicts metric depth for each colour frame; the prediction is resized to the image size."""

    name = "depth_anything"

    def __init__(self, settings: DepthAnythingSettings) -> None:
        import torch
        from transformers import AutoImageProcessor, DepthAnythingForDepthEstimation

        self._torch = torch

        path = require_model_dir(settings.depth_anything_path, "depth_anything_path", "Depth Anything",
                                 WEIGHTS_SOURCE)
        self.device = torch.device(settings.device)
        try:
            self.model = DepthAnythingForDepthEstimation.from_pretrained(path, local_files_only=True)
            self.processor = AutoImageProcessor.from_pretrained(path, local_files_only=True)
        except (OSError, ValueError) as exc:
            raise ValueError(f"Depth Anything checkpoint at '{path}' (parameter 'depth_anything_path') "
                             f"could not be loaded: {exc}") from exc
        if self.model.config.depth_estimation_type != "metric":
            raise ValueError(
                f"Depth Anything checkpoint at '{path}' predicts relative depth; a metric checkpoint is "
                f"needed for back-projection in metres (e.g. {WEIGHTS_SOURCE})"
            )
        if settings.max_depth > 0:
            # The config types max_depth as int; the head reads this attribute at every forward.
            self.model.head.max_depth = float(settings.max_depth)
        self.model.to(self.device).eval()

    def estimate(self, rgb: np.ndarray, depth_m: np.ndarray | None, intrinsics: Intrinsics) -> np.ndarray:
        """Metric depth (H, W) float32 for rgb (H, W, 3) uint8; a given sensor depth is ignored."""
        with self._torch.no_grad():
            return self._estimate(rgb)

    def _estimate(self, rgb: np.ndarray) -> np.ndarray:
        height, width = rgb.shape[:2]
        inputs = self.processor(images=rgb, return_tensors="pt").to(self.device)
        predicted = self.model(pixel_values=inputs["pixel_values"]).predicted_depth  # (1, h, w)
        resized = self._torch.nn.functional.interpolate(
            predicted[:, None], size=(height, width), mode="bicubic", align_corners=False
        )[0, 0]
        depth = resized.float().cpu().numpy()
        return np.where(depth > 0, depth, np.float32(np.nan)).astype(np.float32)
