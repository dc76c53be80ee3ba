"""Regroup a padded scene batch into a padded batch of instances (and scatter results back)."""

from __future__ import annotations

from dataclasses import dataclass

import torch


@dataclass
class InstanceBatch:
    """Instances of a scene batch laid out as a padded batch of clouds.

    Attributes:
        index: (G, Pmax) int64 point index into the scene's N (0 where padded).
        mask: (G, Pmax) bool, True for real points.
        batch: (G,) int64 scene of each instance.
        instance_id: (G,) int64 instance label inside its scene.
        counts: (G,) int64 real points per instance.
    """

    index: torch.Tensor
    mask: torch.Tensor
    batch: torch.Tensor
    instance_id: torch.Tensor
    counts: torch.Tensor

    def gather(self, x: torch.Tensor) -> torch.Tensor:
        """(B, N, C) scene tensor -> (G, Pmax, C) instance tensor (padding rows copy point 0)."""
        return x[self.batch.unsqueeze(1), self.index]

    def scatter(self, y: torch.Tensor, n: int, fill: float = 0.0) -> torch.Tensor:
        """(G, Pmax, C) or (G, Pmax) instance tensor -> (B, N, C) / (B, N) scene tensor."""
        b = int(self.batch.max()) + 1 if len(self.batch) else 0
        out = y.new_full((b, n, *y.shape[2:]), fill)
        bi = self.batch.unsqueeze(1).expand_as(self.index)[self.mask]
        out[bi, self.index[self.mask]] = y[self.mask]
        return out


def group_by_instance(instance: torch.Tensor, num_scenes: int | None = None) -> InstanceBatch:
    """Build an `InstanceBatch` from per-point labels.

    Args:
        instance: (B, N) int64 labels, -1 for padding (or points to ignore).
        num_scenes: B (defaults to instance.shape[0]); every scene needs at least one labelled point.

    Returns:
        InstanceBatch with instances ordered by (scene, label).
    """
    bsz, n = instance.shape
    groups: list[tuple[int, int, torch.Tensor]] = []
    for b in range(bsz):
        labels = instance[b]
        ids = torch.unique(labels[labels >= 0])
        if len(ids) == 0:
            raise ValueError(f"scene {b} of the batch has no labelled points")
        for i in ids.tolist():
            groups.append((b, i, torch.nonzero(labels == i).flatten()))
    pmax = max(len(g[2]) for g in groups)
    index = torch.zeros(len(groups), pmax, dtype=torch.long, device=instance.device)
    mask = torch.zeros(len(groups), pmax, dtype=torch.bool, device=instance.device)
    for j, (_, _, idx) in enumerate(groups):
        index[j, : len(idx)] = idx
        mask[j, : len(idx)] = True
    dev = instance.device
    return InstanceBatch(
        index=index,
        mask=mask,
        batch=torch.tensor([g[0] for g in groups], dtype=torch.long, device=dev),
        instance_id=torch.tensor([g[1] for g in groups], dtype=torch.long, device=dev),
        counts=mask.sum(1),
    )
