"""Compact PointNet++-style point encoder trained from scratch, run per instance (or per scene).

Swappable: `build_point_encoder(cfg)` is the one place that maps `encoder.kind` to a module; a
pretrained encoder (the paper's Uni3D) plugs in by adding a kind whose module has the same forward.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

from .configuration_compassnet import PointEncoderConfig
from .ops import ball_query, interpolation_weights, inverse_distance_interpolate, knn_points, sample_farthest_points


def mlp(dims: list[int], last_act: bool = True) -> nn.Sequential:
    """Linear -> LayerNorm -> ReLU stack (no BatchNorm: padded batches and DDP stay exact)."""
    layers: list[nn.Module] = []
    for i in range(len(dims) - 1):
        layers.append(nn.Linear(dims[i], dims[i + 1]))
        if i < len(dims) - 2 or last_act:
            layers += [nn.LayerNorm(dims[i + 1]), nn.ReLU(inplace=True)]
    return nn.Sequential(*layers)


def _gather(x: torch.Tensor, idx: torch.Tensor) -> torch.Tensor:
    """X (G, P, C), idx (G, S, K) -> (G, S, K, C).

    Picks whole rows of the flattened (G * P, C) tensor with index_select, which copies each row in one
    go: an order of magnitude faster than torch.gather with an index expanded over C.
    """
    g, p, c = x.shape
    rows = idx + torch.arange(g, device=idx.device).view(g, 1, 1) * p
    return x.reshape(g * p, c).index_select(0, rows.flatten()).view(*idx.shape, c)


def linear_of_interpolated(
    linear: nn.Linear, weights: torch.Tensor, sparse: torch.Tensor, dense: torch.Tensor | None = None
) -> torch.Tensor:
    """`linear(cat([weights @ sparse, dense], -1))` without interpolating `sparse` to every point first.

    weights (G, P, S) (interpolation_weights), sparse (G, S, Cs), dense (G, P, Cd) or None -> (G, P, out).
    Matrix products associate, so the layer's columns for the interpolated part multiply the S sparse
    rows instead of the P interpolated ones: with S << P this removes the layer's largest product and the
    (G, P, Cs + Cd) concatenation.
    """
    w_sparse, w_dense = linear.weight.split([sparse.shape[-1], linear.in_features - sparse.shape[-1]], dim=1)
    base = linear.bias if dense is None else F.linear(dense, w_dense, linear.bias)
    return torch.baddbmm(base, weights, F.linear(sparse, w_sparse))


class SetAbstraction(nn.Module):
    """FPS centres, grouping, shared MLP on [relative xyz / radius, features], max-pool."""

    def __init__(self, in_dim: int, out_dim: int, num_centres: int, radius: float, k: int, cfg: PointEncoderConfig):
        super().__init__()
        self.num_centres, self.radius, self.k = num_centres, radius, k
        self.grouping, self.ref_points = cfg.grouping, cfg.ref_points
        self.mlp = mlp([in_dim + 3, out_dim // 2, out_dim])

    def forward(
        self, xyz: torch.Tensor, feats: torch.Tensor, mask: torch.Tensor, density: float
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """Xyz (G,P,3), feats (G,P,C), mask (G,P) -> centres (G,S,3), features (G,S,D), centre mask (G,S)."""
        cidx = sample_farthest_points(xyz, mask, self.num_centres)  # (G, S)
        centres = torch.gather(xyz, 1, cidx.unsqueeze(-1).expand(-1, -1, 3))
        if self.grouping == "ball":
            nidx = ball_query(centres, xyz, mask, self.radius, self.k)
        else:
            # kNN at the reference density: take k*s nearest and keep every s-th, so the group covers
            # the same surface when the cloud is s times denser than in training
            s = max(1, round(density))
            _, nidx = knn_points(centres, xyz, mask, self.k * s)
            nidx = nidx[..., ::s]
        rel = (_gather(xyz, nidx) - centres.unsqueeze(2)) / self.radius  # (G, S, K, 3)
        h = self.mlp(torch.cat([rel, _gather(feats, nidx)], dim=-1)).amax(dim=2)  # (G, S, D)
        return centres, h, torch.ones_like(cidx, dtype=torch.bool)


class PointNet2Encoder(nn.Module):
    """Two set-abstraction levels, a global feature and two feature-propagation levels -> (G, P, dim)."""

    def __init__(self, cfg: PointEncoderConfig):
        super().__init__()
        self.cfg = cfg
        in_dim = 7  # local xyz (unit sphere of the group), scene xyz, group scale
        d1, d2 = cfg.sa_dims
        self.sa1 = SetAbstraction(in_dim, d1, cfg.num_centres[0], cfg.radii[0], cfg.group_sizes[0], cfg)
        self.sa2 = SetAbstraction(d1, d2, cfg.num_centres[1], cfg.radii[1], cfg.group_sizes[1], cfg)
        self.fp2 = mlp([d2 + d1 + d2, d2])
        self.fp1 = mlp([d2 + in_dim, cfg.dim, cfg.dim])

    def forward(self, xyz: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
        """Encode padded groups of points.

        Args:
            xyz: (G, P, 3) scene-normalised coordinates of each group's points.
            mask: (G, P) bool, True for real points.

        Returns:
            (G, P, dim) per-point features (padding rows are meaningless).
        """
        m = mask.unsqueeze(-1).to(xyz.dtype)
        count = m.sum(1).clamp_min(1)  # (G, 1)
        centre = (xyz * m).sum(1, keepdim=True) / count.unsqueeze(1)
        scale = ((xyz - centre).norm(dim=-1) * mask).amax(dim=1).clamp_min(1e-6)  # (G,)
        local = (xyz - centre) / scale.view(-1, 1, 1)
        feats = torch.cat([local, xyz, scale.view(-1, 1, 1).expand(-1, xyz.shape[1], 1)], dim=-1)
        density = float(count.max()) / self.cfg.ref_points
        # grouping frame: unit sphere of the group (instance-bounded) or of the scene (global)
        frame = local if self.cfg.instance_bounded else xyz
        c1, h1, m1 = self.sa1(frame, feats, mask, density)  # (G, S1, 3), (G, S1, d1)
        c2, h2, m2 = self.sa2(c1, h1, m1, 1.0)  # (G, S2, 3), (G, S2, d2)
        glob = h2.amax(dim=1, keepdim=True)  # (G, 1, d2)
        up2 = inverse_distance_interpolate(c1, c2, m2, h2, k=3)
        h1 = self.fp2(torch.cat([up2, h1, glob.expand(-1, h1.shape[1], -1)], dim=-1))  # (G, S1, d2)
        # fp1 on [h1 interpolated at every point, feats]; its first layer folded into the interpolation
        weights = interpolation_weights(frame, c1, m1, k=3)  # (G, P, S1)
        return self.fp1[1:](linear_of_interpolated(self.fp1[0], weights, h1, feats))  # (G, P, dim)


def build_point_encoder(cfg: PointEncoderConfig) -> nn.Module:
    """Map `cfg.kind` to an encoder module."""
    if cfg.kind == "pointnet2":
        return PointNet2Encoder(cfg)
    raise ValueError(f"unknown point encoder kind {cfg.kind!r}")
