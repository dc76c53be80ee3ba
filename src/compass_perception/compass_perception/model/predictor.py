"""CompassPredictor: the one inference entry point (used by compass-infer and the compassnet node).

Loads a checkpoint directory (model.safetensors + config.yaml; None = the shipped checkpoint) and
predicts per-point affordance, per-instance scores and the target instance (-1 = abstain) for one
scene and one intent. Instance labels, when not given, come from the radius-graph connected
components of ICI step 1.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from .modeling_compassnet import INSTANCE, POINTS, TEXT, CompassNet
from .ops import radius_graph_components

SHIPPED_CHECKPOINT = Path(__file__).resolve().parent.parent / "checkpoints" / "compassnet"


@dataclass
class Prediction:
    """One scene's result.

    affordance (N,) float32 in [0, 1]; instance_ids (K,) int64 (the labels used, sorted);
    instance_scores (K,) float32; target_instance int (an id from instance_ids, -1 = abstain);
    max_affordance float.
    """

    affordance: np.ndarray
    instance_ids: np.ndarray
    instance_scores: np.ndarray
    target_instance: int
    max_affordance: float


def default_checkpoint() -> Path:
    """The checkpoint shipped inside the package."""
    return SHIPPED_CHECKPOINT


def checkpoint_dir(path: str | Path | None = None) -> Path:
    """The directory `path` names: itself, a shipped checkpoint's name, a weights file's folder; None = default."""
    path = Path(path) if path else default_checkpoint()
    if not path.exists() and (SHIPPED_CHECKPOINT.parent / path).is_dir():
        path = SHIPPED_CHECKPOINT.parent / path  # the name of a checkpoint shipped in the package
    return path.parent if path.is_file() else path


def weights_sha256(path: str | Path | None = None) -> str:
    """sha256 (hex) of the weights of the checkpoint `path` names (see checkpoint_dir); what results record."""
    import hashlib

    from .modeling_compassnet import WEIGHTS_FILE

    return hashlib.sha256((checkpoint_dir(path) / WEIGHTS_FILE).read_bytes()).hexdigest()


def validate_inputs(
    points: np.ndarray, instance: np.ndarray | None, intent: str
) -> tuple[np.ndarray, np.ndarray | None]:
    """Check shapes/values and return (points float32 (N,3), instance int64 (N,) or None)."""
    if not isinstance(intent, str) or not intent.strip():
        raise ValueError("intent must be a non-empty string")
    pts = np.asarray(points)
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise ValueError(f"points must have shape (N, 3), got {pts.shape}")
    if pts.shape[0] == 0:
        raise ValueError("points is empty: the cloud has no points")
    if not np.issubdtype(pts.dtype, np.number):
        raise ValueError(f"points must be numeric, got dtype {pts.dtype}")
    pts = pts.astype(np.float32)
    if not np.isfinite(pts).all():
        raise ValueError(f"points contains {int((~np.isfinite(pts)).any(1).sum())} rows with NaN or inf")
    if instance is None:
        return pts, None
    inst = np.asarray(instance)
    if inst.shape != (pts.shape[0],):
        raise ValueError(f"instance must have shape ({pts.shape[0]},) to match points, got {inst.shape}")
    if not np.issubdtype(inst.dtype, np.integer):
        if np.issubdtype(inst.dtype, np.floating) and np.isfinite(inst).all() and (inst == np.round(inst)).all():
            inst = inst.astype(np.int64)
        else:
            raise ValueError(f"instance must hold integer labels, got dtype {inst.dtype}")
    if (inst < 0).any():
        raise ValueError("instance labels must be >= 0")
    return pts, inst.astype(np.int64)


class CompassPredictor:
    """Wraps a loaded CompassNet for single-scene inference."""

    def __init__(self, model: CompassNet, device: str | torch.device = "cpu"):
        self.device = torch.device(device)
        self.model = model.to(self.device).eval()
        self.config = model.cfg

    @classmethod
    def from_checkpoint(cls, path: str | Path | None = None, device: str | torch.device = "cpu",
                        text_path: str | Path | None = None) -> CompassPredictor:
        """Load a checkpoint directory; None = the default shipped one.

        `path` is a run's final/ or checkpoint/ dir, or the name of a checkpoint shipped in the package's
        checkpoints/ folder. `text_path`: the local directory of the text encoder of a checkpoint trained
        with `text.kind: hf` (a local transformers model); None = its recorded path.
        """
        path = checkpoint_dir(path)
        if not path.is_dir():
            raise ValueError(
                f"checkpoint {path} not found: pass a directory written by compass-train "
                "(runs/NAME/final) or reinstall compass_perception for the shipped one"
            )
        return cls(CompassNet.from_pretrained(path, text_path=text_path), device)

    def instances_from_components(self, points: np.ndarray) -> np.ndarray:
        """Instance labels (N,) from radius-graph connected components (ICI step 1)."""
        return radius_graph_components(points, self.config.ici.component_radius)

    def predict(self, points: np.ndarray, instance: np.ndarray | None, intent: str) -> Prediction:
        """Predict for one scene.

        Args:
            points: (N, 3) float32, metric, any frame (the model normalises it).
            instance: (N,) int labels >= 0, or None for radius-graph components.
            intent: the user's intent text.
        """
        pts, inst = validate_inputs(points, instance, intent)
        if inst is None:
            inst = self.instances_from_components(pts)
        batch = {
            POINTS: torch.from_numpy(pts).unsqueeze(0),
            INSTANCE: torch.from_numpy(inst).unsqueeze(0),
            TEXT: [intent.strip()],
        }
        out = self.model.predict(batch)
        keep = out.instance_ids[0] >= 0
        return Prediction(
            affordance=out.affordance[0].cpu().numpy().astype(np.float32),
            instance_ids=out.instance_ids[0][keep].cpu().numpy().astype(np.int64),
            instance_scores=out.instance_scores[0][keep].cpu().numpy().astype(np.float32),
            target_instance=int(out.target_instance[0]),
            max_affordance=float(out.max_affordance[0]),
        )
