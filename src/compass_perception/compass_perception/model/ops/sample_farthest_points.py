"""Farthest point sampling on padded batches of clouds."""

from __future__ import annotations

import torch


def sample_farthest_points(points: torch.Tensor, mask: torch.Tensor, k: int) -> torch.Tensor:
    """Pick `k` farthest-point-sampled indices per cloud, starting at the first real point.

    Args:
        points: (G, P, 3) clouds, padded.
        mask: (G, P) bool, True for real points; every cloud needs at least one.
        k: number of samples. Clouds with fewer than `k` real points repeat already chosen points.

    Returns:
        (G, k) int64 indices into P (always real points).
    """
    g, p, _ = points.shape
    if not bool(mask.any(dim=1).all()):
        raise ValueError("sample_farthest_points: every cloud needs at least one real point")
    points = points.detach()
    idx = torch.empty(g, k, dtype=torch.long, device=points.device)
    # padding gets -1 so it is never the farthest; chosen real points drop to 0
    inf = torch.full((g, p), float("inf"), device=points.device, dtype=points.dtype)
    dist = torch.where(mask, inf, torch.full_like(inf, -1.0))
    cur = mask.to(torch.int8).argmax(dim=1)
    rows = torch.arange(g, device=points.device)
    pt = points.transpose(1, 2).contiguous()  # (G, 3, P)
    sq = (pt * pt).sum(1, keepdim=True)  # (G, 1, P)
    for i in range(k):
        idx[:, i] = cur
        c = points[rows, cur].unsqueeze(1)  # (G, 1, 3)
        # |p - c|^2 = |p|^2 - 2 p.c + |c|^2 in one batched matmul (the loop is the hot spot of training)
        d = (torch.baddbmm(sq, c, pt, alpha=-2.0) + (c * c).sum(-1, keepdim=True)).squeeze(1)
        dist = torch.where(mask, torch.minimum(dist, d), dist)
        cur = dist.argmax(dim=1)
    return idx


def sample_farthest_points_reference(points: torch.Tensor, mask: torch.Tensor, k: int) -> torch.Tensor:
    """Slow per-cloud loop with the same contract as `sample_farthest_points` (for tests)."""
    out = []
    for pts, m in zip(points, mask, strict=True):
        real = torch.nonzero(m).flatten()
        chosen = [int(real[0])]
        best = torch.full((len(real),), float("inf"), dtype=pts.dtype)
        for _ in range(k - 1):
            best = torch.minimum(best, ((pts[real] - pts[chosen[-1]]) ** 2).sum(-1))
            chosen.append(int(real[int(best.argmax())]))
        out.append(torch.tensor(chosen))
    return torch.stack(out)
