"""Inverse-distance interpolation of features from sparse centres to dense points."""

from __future__ import annotations

import torch

from .knn import knn_points


def inverse_distance_interpolate(
    points: torch.Tensor,
    centres: torch.Tensor,
    centre_mask: torch.Tensor,
    features: torch.Tensor,
    k: int = 3,
    power: int = 1,
    eps: float = 1e-8,
) -> torch.Tensor:
    """Interpolate centre features at points: w_ij = d_ij^-power / sum_l d_il^-power over k nearest.

    Args:
        points: (G, P, 3) where features are wanted.
        centres: (G, S, 3) where features are known.
        centre_mask: (G, S) bool, True for real centres.
        features: (G, S, C).
        k: nearest centres used (k_p in the paper); k=1 copies the nearest centre's feature.
        power: 1 for 1/d, 2 for 1/d^2.
        eps: added to d^power so a point on a centre takes that centre's feature.

    Returns:
        (G, P, C).
    """
    k = min(k, centres.shape[1])
    dist2, idx = knn_points(points, centres, centre_mask, k)
    d = dist2.clamp_min(0).sqrt()
    w = 1.0 / (d.pow(power) + eps)
    w = w / w.sum(-1, keepdim=True)
    g, p, _ = idx.shape
    c = features.shape[-1]
    # gather from the (G, S, C) tensor itself: expanding it to (G, P, S, C) makes backward allocate that
    gathered = torch.gather(features, 1, idx.reshape(g, p * k, 1).expand(-1, -1, c)).view(g, p, k, c)
    return (w.unsqueeze(-1) * gathered).sum(2)
