"""Shape-profile prior over object categories (project addition, HeadConfig.shape_prior).

CompassNet's category head reads a point encoder trained from scratch, mostly on procedural shapes; on
real objects it has not seen it often names the wrong tool (a kitchen knife read as a wrench). This module
gives a second, coarse opinion from the instance's metric outline alone: how long, wide and tall it is,
and how its width, height and points are spread along its long axis, the outline a person uses to tell a
knife from a wrench or a fork. A small MLP maps that profile to a distribution over the library's
categories, and the category head's distribution is multiplied by it (a product of experts):

    log p(c | k) = log p_geom(c | k) + weight * log p_profile(c | k) - log Z.

The profile is computed from metric points with z up (the frame the match's size features use); it does
not depend on the instance's position or heading on the table. `compass-fit-shape-prior` fits the MLP to
a benchmark's training split and writes it into a checkpoint.
"""

from __future__ import annotations

import torch
from torch import nn

#: bins along the instance's long axis
BINS = 8
#: log length, width and height; log width/length and height/length; width, height and point share per bin
N_FEATURES = 5 + 3 * BINS


def profile_descriptor(points: torch.Tensor) -> torch.Tensor:
    """Outline features (N_FEATURES,) of one instance's metric points (M, 3), z up.

    Long axis: the principal axis of the points' horizontal coordinates. Extents are 2nd-98th percentile
    ranges (robust to a few flying pixels). Bins run along the long axis; the end whose half is wider
    comes first, so the profile is the same whichever way the object points.
    """
    p = points.to(torch.float64)
    out = torch.zeros(N_FEATURES, dtype=torch.float64)
    if p.shape[0] < 5:
        return out.float()
    xy = p[:, :2] - p[:, :2].mean(0)
    _, vecs = torch.linalg.eigh(xy.T @ xy / p.shape[0])
    a, b, z = xy @ vecs[:, 1], xy @ vecs[:, 0], p[:, 2]
    q = torch.tensor([0.02, 0.98], dtype=torch.float64)
    a_lo, a_hi = torch.quantile(a, q)
    b_lo, b_hi = torch.quantile(b, q)
    z_lo, z_hi = torch.quantile(z, q)
    length, width, height = (a_hi - a_lo).clamp_min(1e-3), (b_hi - b_lo).clamp_min(1e-3), (z_hi - z_lo).clamp_min(1e-3)
    t = ((a - a_lo) / length).clamp(0, 0.999)
    k = (t * BINS).long()
    wid, hgt, share = (torch.zeros(BINS, dtype=torch.float64) for _ in range(3))
    for i in range(BINS):
        m = k == i
        if int(m.sum()) >= 2:
            wid[i] = (b[m].max() - b[m].min()) / width
            hgt[i] = (z[m].max() - z_lo) / height
            share[i] = m.double().mean()
    if wid[: BINS // 2].sum() < wid[BINS // 2:].sum():
        wid, hgt, share = wid.flip(0), hgt.flip(0), share.flip(0)
    sizes = torch.log(torch.stack([length, width, height, width / length, height / length]))
    return torch.cat([sizes, wid, hgt, share]).float()


def profile_descriptors(points: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
    """Outline features (G, N_FEATURES) of G padded instances: points (G, P, 3) metric z up, mask (G, P)."""
    rows = [profile_descriptor(points[g][mask[g]].detach().cpu()) for g in range(points.shape[0])]
    if not rows:
        return torch.zeros(0, N_FEATURES, device=points.device)
    return torch.stack(rows).to(points.device)


class ShapePrior(nn.Module):
    """Category log-probabilities from the outline: standardised features -> MLP -> log-softmax."""

    def __init__(self, n_categories: int, hidden: int = 64):
        super().__init__()
        self.register_buffer("feature_mean", torch.zeros(N_FEATURES))
        self.register_buffer("feature_std", torch.ones(N_FEATURES))
        self.net = nn.Sequential(nn.Linear(N_FEATURES, hidden), nn.ReLU(), nn.Linear(hidden, n_categories))

    def log_probs_of(self, features: torch.Tensor) -> torch.Tensor:
        """(G, N_FEATURES) -> (G, C) log-probabilities."""
        x = (features - self.feature_mean) / self.feature_std
        return self.net(x).log_softmax(-1)

    def forward(self, points: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
        """Padded instances (G, P, 3) metric z up, mask (G, P) -> (G, C) log-probabilities."""
        return self.log_probs_of(profile_descriptors(points, mask))

    def fit(self, features: torch.Tensor, labels: torch.Tensor, steps: int = 150, lr: float = 3e-3,
            weight_decay: float = 1e-3, seed: int = 0) -> float:
        """Full-batch AdamW on (features (N, F), labels (N,)); classes weighted by inverse frequency.

        Returns the training accuracy.
        """
        if features.ndim != 2 or features.shape[1] != N_FEATURES or len(features) != len(labels):
            raise ValueError(f"fit needs features (N, {N_FEATURES}) and labels (N,), got "
                             f"{tuple(features.shape)} and {tuple(labels.shape)}")
        torch.manual_seed(seed)
        for layer in self.net:
            if isinstance(layer, nn.Linear):
                layer.reset_parameters()
        self.feature_mean.copy_(features.mean(0))
        self.feature_std.copy_(features.std(0).clamp_min(1e-3))
        counts = torch.bincount(labels, minlength=self.net[-1].out_features).float()
        weight = torch.where(counts > 0, counts.sum() / counts.clamp_min(1) / (counts > 0).sum(), 0.0)
        opt = torch.optim.AdamW(self.net.parameters(), lr=lr, weight_decay=weight_decay)
        loss_fn = nn.NLLLoss(weight=weight)
        self.train()
        for _ in range(steps):
            opt.zero_grad()
            loss_fn(self.log_probs_of(features), labels).backward()
            opt.step()
        self.eval()
        with torch.no_grad():
            return float((self.log_probs_of(features).argmax(-1) == labels).float().mean())
