"""Ball grouping (PointNet++ convention) on padded batches of clouds."""

from __future__ import annotations

import torch

from .knn import squared_distances


def ball_query(
    query: torch.Tensor, points: torch.Tensor, mask: torch.Tensor, radius: float, k: int
) -> torch.Tensor:
    """Return the first `k` real points (in index order) within `radius` of each query point.

    Taking points in index order rather than the nearest ones keeps the group's spatial extent fixed
    when the cloud is denser (train at 512 points, evaluate at 2048). Groups with fewer than `k`
    members repeat their first member; a query with no real point in the ball falls back to its
    nearest real point.

    Args:
        query: (G, S, 3).
        points: (G, P, 3), padded.
        mask: (G, P) bool, True for real points.
        radius: ball radius, same units as the points.
        k: group size.

    Returns:
        (G, S, k) int64 indices into P.
    """
    p = points.shape[1]
    d2 = squared_distances(query, points)
    inside = (d2 <= radius * radius) & mask.unsqueeze(1)
    order = torch.arange(p, device=points.device, dtype=query.dtype).expand_as(d2)
    key = torch.where(inside, order, torch.full_like(order, float(p)))
    k_eff = min(k, p)
    key_k, idx = key.topk(k_eff, dim=-1, largest=False, sorted=True)
    if k_eff < k:
        key_k = torch.cat([key_k, key_k.new_full((*key_k.shape[:2], k - k_eff), float(p))], dim=-1)
        idx = torch.cat([idx, idx[..., :1].expand(-1, -1, k - k_eff)], dim=-1)
    nearest = d2.masked_fill(~mask.unsqueeze(1), float("inf")).argmin(dim=-1, keepdim=True)
    first = torch.where(key_k[..., :1] < p, idx[..., :1], nearest)
    return torch.where(key_k < p, idx, first.expand_as(idx))


def ball_query_reference(
    query: torch.Tensor, points: torch.Tensor, mask: torch.Tensor, radius: float, k: int
) -> torch.Tensor:
    """Slow loop with the same contract as `ball_query` (for tests)."""
    out = []
    for q, pts, m in zip(query, points, mask, strict=True):
        rows = []
        for qi in q:
            d2 = ((pts - qi) ** 2).sum(-1)
            members = [j for j in range(len(pts)) if bool(m[j]) and float(d2[j]) <= radius * radius][:k]
            if not members:
                members = [int(d2.masked_fill(~m, float("inf")).argmin())]
            members += [members[0]] * (k - len(members))
            rows.append(torch.tensor(members))
        out.append(torch.stack(rows))
    return torch.stack(out)
