"""k nearest neighbours between padded batches of clouds."""

from __future__ import annotations

import torch


def squared_distances(query: torch.Tensor, points: torch.Tensor) -> torch.Tensor:
    """Squared distances (G, S, P) between query (G, S, 3) and points (G, P, 3), as one batched product.

    |q|^2 + |p|^2 - 2 q.p: the arithmetic torch.cdist uses for clouds this size, without its square root
    (which knn_points squared again); about half the time of cdist(...).pow(2) on one thread. Values may
    dip a rounding error below zero where points coincide.
    """
    d2 = torch.baddbmm((points * points).sum(-1).unsqueeze(1), query, points.transpose(1, 2), alpha=-2)
    return d2.add_((query * query).sum(-1, keepdim=True))


def knn_points(
    query: torch.Tensor, points: torch.Tensor, mask: torch.Tensor, k: int
) -> tuple[torch.Tensor, torch.Tensor]:
    """Find the `k` nearest real points of each query point.

    Args:
        query: (G, S, 3).
        points: (G, P, 3), padded.
        mask: (G, P) bool, True for real points (at least one per cloud).
        k: neighbours; when a cloud has fewer than `k` real points the nearest one fills the rest.

    Returns:
        dist2 (G, S, k) squared distances, ascending, and idx (G, S, k) int64 into P.
    """
    d2 = squared_distances(query, points)
    d2.masked_fill_(~mask.unsqueeze(1), float("inf"))
    k_eff = min(k, points.shape[1])
    dist, idx = d2.topk(k_eff, dim=-1, largest=False)
    if k_eff < k:
        pad = k - k_eff
        dist = torch.cat([dist, dist[..., :1].expand(-1, -1, pad)], dim=-1)
        idx = torch.cat([idx, idx[..., :1].expand(-1, -1, pad)], dim=-1)
    short = torch.isinf(dist)
    if bool(short.any()):
        dist = torch.where(short, dist[..., :1].expand_as(dist), dist)
        idx = torch.where(short, idx[..., :1].expand_as(idx), idx)
    return dist, idx


def knn_points_reference(
    query: torch.Tensor, points: torch.Tensor, mask: torch.Tensor, k: int
) -> tuple[torch.Tensor, torch.Tensor]:
    """Slow loop with the same contract as `knn_points` (for tests)."""
    dists, idxs = [], []
    for q, pts, m in zip(query, points, mask, strict=True):
        real = torch.nonzero(m).flatten()
        d_rows, i_rows = [], []
        for qi in q:
            d = ((pts[real] - qi) ** 2).sum(-1)
            order = torch.argsort(d, stable=True)[:k]
            di, ii = d[order], real[order]
            if len(order) < k:
                di = torch.cat([di, di[:1].expand(k - len(order))])
                ii = torch.cat([ii, ii[:1].expand(k - len(order))])
            d_rows.append(di)
            i_rows.append(ii)
        dists.append(torch.stack(d_rows))
        idxs.append(torch.stack(i_rows))
    return torch.stack(dists), torch.stack(idxs)
