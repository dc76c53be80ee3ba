"""Inverse-distance interpolation of features from sparse centres to dense points."""

from __future__ import annotations

import torch

from .knn import knn_points


def interpolation_weights(
    points: torch.Tensor,
    centres: torch.Tensor,
    centre_mask: torch.Tensor,
    k: int = 3,
    power: int = 1,
    eps: float = 1e-8,
) -> torch.Tensor:
    """Inverse-distance weights w_ij = d_ij^-power / sum_l d_il^-power over the k nearest centres.

    Returned as a dense (G, P, S) matrix, zero off each point's k nearest centres, so that
    interpolating is one batched product `weights @ features` (on a CPU about four times faster than
    gathering (G, P, k, C) neighbour features and reducing them, at 2048 points and 64 centres), and a
    linear layer after the interpolation can run on the S centres instead of the P points (matrix
    products associate).

    Args:
        points: (G, P, 3) where features are wanted.
        centres: (G, S, 3) where features are known.
        centre_mask: (G, S) bool, True for real centres.
        k: nearest centres used (k_p in the paper); k=1 copies the nearest centre's feature.
        power: 1 for 1/d, 2 for 1/d^2.
        eps: added to d^power so a point on a centre takes that centre's feature.

    Returns:
        (G, P, S); each row sums to 1.
    """
    k = min(k, centres.shape[1])
    dist2, idx = knn_points(points, centres, centre_mask, k)
    d = dist2.clamp_min(0).sqrt()
    w = 1.0 / (d.pow(power) + eps)
    w = w / w.sum(-1, keepdim=True)
    # scatter_add: a nearest centre repeated to fill k (fewer than k real centres) keeps all its weight
    return w.new_zeros(*idx.shape[:2], centres.shape[1]).scatter_add_(2, idx, w)


def inverse_distance_interpolate(
    points: torch.Tensor,
    centres: torch.Tensor,
    centre_mask: torch.Tensor,
    features: torch.Tensor,
    k: int = 3,
    power: int = 1,
    eps: float = 1e-8,
) -> torch.Tensor:
    """Interpolate centre features (G, S, C) at points (G, P, 3) -> (G, P, C); see interpolation_weights."""
    return torch.bmm(interpolation_weights(points, centres, centre_mask, k, power, eps), features)
