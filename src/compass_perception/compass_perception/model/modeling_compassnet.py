"""CompassNet: point encoder + text encoder + ICI (or global fusion) + heads, with the BCR losses.

Paper names kept: ICI (Instance-bounded Cross Injection, steps 1-3), BCR (Bi-level Contrastive
Refinement: TG-Softmax, TP-HardNeg), with the paper's equations (docs/compassnet.md walks through them).
`CompassNet.forward(batch) -> (loss, logs)` trains; `CompassNet.predict(batch)` infers.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import torch
import torch.nn.functional as F
from torch import nn

from .configuration_compassnet import CompassNetConfig, ExperimentConfig, config_from_dict, save_config
from .ops import InstanceBatch, group_by_instance, interpolation_weights, knn_points, sample_farthest_points
from .point_encoder import _gather, build_point_encoder, linear_of_interpolated, mlp
from .shape_prior import ShapePrior
from .text_encoder import TextEncoder, masked_mean, resolve_text_path, sentence_embedding

# batch keys (docs/DEVELOPING.md, benchmark collate)
POINTS = "points"  # (B, N, 3) float32, metric, any frame
INSTANCE = "instance"  # (B, N) int64, -1 = padding
AFFORDANCE = "affordance"  # (B, N) float32 soft GT (training only)
LENGTHS = "lengths"  # (B,)
TEXT = "text"  # list[str]
TARGET_INSTANCE = "target_instance"  # (B,) int64, -1 = negative query
NEGATIVE = "negative"  # (B,) bool
# optional, multi-query batches: POINTS/INSTANCE hold S scenes, every other key Q queries, and
# SCENE_INDEX (Q,) int64 says which scene each query is about (the point encoder runs once per scene)
SCENE_INDEX = "scene_index"
# optional, training only: (S, Kmax) int64 category index of each instance id of each scene (-1 = none)
INSTANCE_CATEGORY = "instance_category"
# optional, training only, with head.match_categories: (B,) int64 category the intent asks for
# (vocabulary.CATEGORY_INDEX; len(CATEGORIES) = "none", no object of the library; -1 = unknown)
INTENT_CATEGORY = "intent_category"

WEIGHTS_FILE = "model.safetensors"
CONFIG_FILE = "config.yaml"


@dataclass
class CompassNetOutput:
    """Model outputs for a padded batch.

    affordance (B, N) in [0, 1] (0 on padding); logits (B, N); instance_ids / instance_scores (B, K)
    padded with -1 / -inf; target_instance (B,) (-1 = abstain); max_affordance (B,); best_instance (B,)
    the top-scoring instance whatever the abstention threshold.
    """

    affordance: torch.Tensor
    logits: torch.Tensor
    instance_ids: torch.Tensor
    instance_scores: torch.Tensor
    target_instance: torch.Tensor
    max_affordance: torch.Tensor
    best_instance: torch.Tensor


def normalise_scene(points: torch.Tensor, valid: torch.Tensor) -> torch.Tensor:
    """Centre each scene on its valid points' mean and scale it into the unit sphere.

    points (B, N, 3), valid (B, N) bool -> (B, N, 3); padded points are set to 0.
    """
    m = valid.unsqueeze(-1).to(points.dtype)
    centre = (points * m).sum(1, keepdim=True) / m.sum(1, keepdim=True).clamp_min(1)
    rel = (points - centre) * m
    scale = rel.norm(dim=-1).amax(dim=1).clamp_min(1e-6).view(-1, 1, 1)
    return rel / scale


class RegionGrouping(nn.Module):
    """ICI step 1: FPS region centres per instance, M nearest same-instance neighbours, mean-pool + MLP."""

    def __init__(self, num_regions: int, group_size: int, ref_points: int, dim: int):
        super().__init__()
        self.num_regions, self.group_size, self.ref_points = num_regions, group_size, ref_points
        self.mlp = mlp([2 * dim, dim, dim], last_act=False)

    def forward(
        self, xyz: torch.Tensor, feats: torch.Tensor, mask: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """Xyz (G,P,3), feats (G,P,D), mask (G,P) -> centres (G,Ng,3), members (G,Ng,M), g (G,Ng,D)."""
        cidx = sample_farthest_points(xyz, mask, self.num_regions)
        centres = torch.gather(xyz, 1, cidx.unsqueeze(-1).expand(-1, -1, 3))
        # M scales with the point count so a region covers the same surface at 512 and 2048 points
        m_eff = max(1, round(self.group_size * float(mask.sum(1).max()) / self.ref_points))
        _, members = knn_points(centres, xyz, mask, m_eff)
        pooled = _gather(feats, members).mean(dim=2)  # (G, Ng, D)
        inst = feats.masked_fill(~mask.unsqueeze(-1), float("-inf")).amax(dim=1, keepdim=True)
        g = self.mlp(torch.cat([pooled, inst.expand_as(pooled)], dim=-1))
        return centres, members, g


class ICI(nn.Module):
    """Instance-bounded Cross Injection: region grouping, region-language attention, gated propagation."""

    def __init__(self, cfg: CompassNetConfig):
        super().__init__()
        c, d = cfg.ici, cfg.encoder.dim
        self.cfg = c
        self.grouping = RegionGrouping(c.num_regions, c.group_size, c.group_ref_points, d)
        # step 2: keys/values = text tokens [+ learnable background token b_bg]
        self.attn = nn.MultiheadAttention(d, c.num_heads, batch_first=True)
        self.norm = nn.LayerNorm(d)
        self.background = nn.Parameter(torch.randn(1, 1, d) * 0.02) if c.background_token else None
        self.region_head = nn.Linear(d, 1) if (c.group_loss or cfg.head.instance_score == "region_max") else None
        # step 3: f' = f + alpha (f * sigmoid(MLP(f_lang)))  (or additive injection for the ablation)
        self.gate_mlp = mlp([d, d, d], last_act=False)
        self.alpha = nn.Parameter(torch.tensor(float(c.alpha_init))) if c.gate == "gate" else None

    def forward(
        self, xyz: torch.Tensor, feats: torch.Tensor, mask: torch.Tensor, tokens: torch.Tensor, tmask: torch.Tensor
    ) -> dict[str, torch.Tensor]:
        """Fuse language into the point features of each instance.

        Args:
            xyz: (G, P, 3) scene-normalised points per instance.
            feats: (G, P, D) point features.
            mask: (G, P) bool, real points.
            tokens: (G, L, D) text tokens of each instance's scene.
            tmask: (G, L) bool, valid tokens.

        Returns:
            dict with fused (G,P,D), centres (G,Ng,3), members (G,Ng,M), g_hat (G,Ng,D) and, when the
            region head exists, region_logits (G,Ng).
        """
        centres, members, g = self.grouping(xyz, feats, mask)  # (G,Ng,3), (G,Ng,M), (G,Ng,D)
        kv, kv_mask = tokens, tmask
        if self.background is not None:
            kv = torch.cat([tokens, self.background.expand(tokens.shape[0], -1, -1)], dim=1)
            kv_mask = torch.cat([tmask, tmask.new_ones(tmask.shape[0], 1)], dim=1)
        att, _ = self.attn(g, kv, kv, key_padding_mask=~kv_mask, need_weights=False)
        g_hat = self.norm(g + att)  # (G, Ng, D)
        out = {"centres": centres, "members": members, "g_hat": g_hat}
        if self.region_head is not None:
            out["region_logits"] = self.region_head(g_hat).squeeze(-1)
        k = self.cfg.k_p if self.cfg.propagation == "idw" else 1
        cmask = torch.ones(centres.shape[:2], dtype=torch.bool, device=xyz.device)
        weights = interpolation_weights(xyz, centres, cmask, k=k, power=self.cfg.idw_power)  # (G, P, Ng)
        # MLP(f_lang) with f_lang = g_hat interpolated at the points; its first layer runs on the Ng regions
        lang = self.gate_mlp[1:](linear_of_interpolated(self.gate_mlp[0], weights, g_hat))  # (G, P, D)
        if self.alpha is not None:
            out["fused"] = feats + self.alpha * (feats * torch.sigmoid(lang))
        else:
            out["fused"] = feats + lang
        return out


class GlobalFusion(nn.Module):
    """PointRefer-style fusion: every point attends to the text tokens, over the whole cloud."""

    def __init__(self, cfg: CompassNetConfig):
        super().__init__()
        d = cfg.encoder.dim
        self.attn = nn.MultiheadAttention(d, cfg.ici.num_heads, batch_first=True)
        self.norm = nn.LayerNorm(d)

    def forward(self, feats: torch.Tensor, tokens: torch.Tensor, tmask: torch.Tensor) -> torch.Tensor:
        """Feats (B,N,D), tokens (B,L,D), tmask (B,L) -> fused (B,N,D)."""
        att, _ = self.attn(feats, tokens, tokens, key_padding_mask=~tmask, need_weights=False)
        return self.norm(feats + att)


class BCR(nn.Module):
    """Bi-level Contrastive Refinement heads (training only; unused by `predict`)."""

    def __init__(self, cfg: CompassNetConfig):
        super().__init__()
        d, dc = cfg.encoder.dim, cfg.bcr.dim
        self.adapter = mlp([d, d], last_act=True)  # shared text adapter
        self.to_tg = nn.Linear(d, dc)
        self.to_tp = nn.Linear(d, dc)
        self.region_proj = mlp([d, d, dc], last_act=False)  # z_j = MLP(g_hat_j)
        self.point_proj = nn.Linear(d, dc)


class IntentMatch(nn.Module):
    """Intent matching (project addition, HeadConfig.intent_match): one logit per instance.

    logit_k = <MLP_q(s), MLP_h([max; mean] of instance k's point features; size_k)> / sqrt(Dm) + b, where s
    is the L2-normalised mean of the frozen text encoder's token features (the all-MiniLM-L6-v2 sentence
    embedding) and size_k the log metric extent of instance k (sorted horizontal extents and height:
    the scene and instance normalisations remove absolute size, which tells a cup from a vase).
    The category head then only shapes training (LossConfig.lambda_cat) and is never saved.

    With head.match_categories the logit is factorised through the object categories instead:
    logit_k = a * log sum_c p_t(c | s) p_g(c | k) + b, with p_t a linear softmax over the categories plus
    "none" of the sentence embedding and p_g the category head's softmax over instance k's embedding
    (both kept at inference; no bilinear query MLP).
    """

    def __init__(self, cfg: CompassNetConfig, text_hidden: int):
        super().__init__()
        from compass_perception.benchmark.vocabulary import CATEGORIES

        d, dm = cfg.encoder.dim, cfg.head.match_dim
        self.scale = 1.0 / math.sqrt(dm)
        self.dropout = nn.Dropout(cfg.head.match_dropout)
        self.categories = cfg.head.match_categories
        self.instance = mlp([2 * d + 3, d, dm], last_act=False)
        self.bias = nn.Parameter(torch.zeros(()))
        self.category_head = nn.Linear(dm, len(CATEGORIES))
        self.shape_prior_weight = cfg.head.shape_prior
        self.shape_prior = ShapePrior(len(CATEGORIES)).requires_grad_(False) if cfg.head.shape_prior else None
        if self.categories:
            self.text_category = nn.Linear(text_hidden, len(CATEGORIES) + 1)  # last class: "none"
            self.log_scale = nn.Parameter(torch.zeros(()))  # a = exp(log_scale)
        else:
            self.query = mlp([text_hidden, d, dm], last_act=False)

    def forward(
        self, raw: torch.Tensor, tmask: torch.Tensor, feats_i: torch.Tensor, metric_i: torch.Tensor,
        mask_i: torch.Tensor, batch_of: torch.Tensor,
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor | None]:
        """Match logits of the instances.

        raw (B,L,H) text features, tmask (B,L), feats_i (G,P,D) point features, metric_i (G,P,3) metric
        points (z up), mask_i (G,P), batch_of (G,) -> instance embeddings (G,Dm), logits (G,), and with
        head.match_categories the text classifier's logits (B, C+1) (else None).
        """
        s = sentence_embedding(raw, tmask)  # (B, H)
        s = self.dropout(s)
        mk = mask_i.unsqueeze(-1)
        mx = feats_i.masked_fill(~mk, float("-inf")).amax(1)
        mean = masked_mean(feats_i, mask_i)
        hi = metric_i.masked_fill(~mk, float("-inf")).amax(1)
        lo = metric_i.masked_fill(~mk, float("inf")).amin(1)
        ext = (hi - lo).clamp_min(1e-3)
        horiz = ext[:, :2].sort(dim=1, descending=True).values
        size = torch.log(torch.cat([horiz, ext[:, 2:]], dim=1))  # (G, 3)
        emb = self.instance(torch.cat([mx, mean, size], dim=-1))  # (G, Dm)
        if self.categories:
            text_logits = self.text_category(s)  # (B, C+1)
            p_t = text_logits.softmax(-1)[:, :-1]
            p_g = self.category_probabilities(emb, metric_i, mask_i)  # (G, C)
            agree = (p_t[batch_of] * p_g).sum(-1).clamp_min(1e-6)
            return emb, self.log_scale.exp() * agree.log() + self.bias, text_logits
        return emb, (self.query(s)[batch_of] * emb).sum(-1) * self.scale + self.bias, None

    def category_probabilities(self, emb: torch.Tensor, metric_i: torch.Tensor, mask_i: torch.Tensor) -> torch.Tensor:
        """p_geom (G, C): the category head's softmax, times the shape-profile prior's when head.shape_prior."""
        logits = self.category_head(emb)
        if self.shape_prior is None:
            return logits.softmax(-1)
        prior = self.shape_prior(metric_i, mask_i)
        return (logits.log_softmax(-1) + self.shape_prior_weight * prior).softmax(-1)


def focal_loss(p: torch.Tensor, y: torch.Tensor, valid: torch.Tensor, alpha: float, gamma: float) -> torch.Tensor:
    """LASO/IAGNet focal heatmap loss with soft targets, mean over valid points. p, y, valid: (B, N)."""
    p = p.clamp(1e-6, 1 - 1e-6)
    loss = -alpha * (1 - p).pow(gamma) * y * torch.log(p) - (1 - alpha) * p.pow(gamma) * (1 - y) * torch.log(1 - p)
    return (loss * valid).sum() / valid.sum().clamp_min(1)


def dice_loss(p: torch.Tensor, y: torch.Tensor, valid: torch.Tensor, eps: float = 1e-6) -> torch.Tensor:
    """1.5 - dice+ - dice- per sample (LASO/IAGNet), averaged over the batch. p, y, valid: (B, N)."""
    v = valid.to(p.dtype)
    pos = ((p * y * v).sum(1) + eps) / (((p + y) * v).sum(1) + eps)
    neg = (((1 - p) * (1 - y) * v).sum(1) + eps) / (((2 - p - y) * v).sum(1) + eps)
    return (1.5 - pos - neg).mean()


class CompassNet(nn.Module):
    """The model. Layout in reading order: encoders, fusion (ICI or global), point head, BCR heads."""

    def __init__(self, cfg: CompassNetConfig):
        super().__init__()
        self.cfg = cfg
        d = cfg.encoder.dim
        self.point_encoder = build_point_encoder(cfg.encoder)
        self.text_encoder = TextEncoder(cfg.text, d)
        self.ici = ICI(cfg) if cfg.fusion == "ici" else None
        self.global_fusion = GlobalFusion(cfg) if cfg.fusion == "global" else None
        # regions for TG-Softmax when the fusion has none of its own (training only)
        use_tg = cfg.bcr.enabled and cfg.bcr.tg_softmax
        self.bcr_grouping = (
            RegionGrouping(cfg.ici.num_regions, cfg.ici.group_size, cfg.ici.group_ref_points, d)
            if use_tg and self.ici is None
            else None
        )
        self.head = mlp([d, cfg.head.hidden, 1], last_act=False)
        self.bcr = BCR(cfg) if cfg.bcr.enabled else None
        self.match = IntentMatch(cfg, self.text_encoder.hidden) if cfg.head.intent_match else None

    # ----------------------------------------------------------------------------------------- groups
    def parameter_groups(self) -> dict[str, list[nn.Parameter]]:
        """Parameters by optimiser role.

        'text' (text backbone, when unfrozen), 'backbone' (point encoder), 'ici' (fusion, heads, text
        projection), 'bcr' (training-only heads).
        """
        groups: dict[str, list[nn.Parameter]] = {"text": [], "backbone": [], "ici": [], "bcr": []}
        for name, p in self.named_parameters():
            if not p.requires_grad:
                continue
            if name.startswith("text_encoder.backbone."):
                groups["text"].append(p)
            elif name.startswith("point_encoder."):
                groups["backbone"].append(p)
            elif name.startswith(("bcr.", "bcr_grouping.", *self._unsaved_prefixes())):
                groups["bcr"].append(p)
            else:
                groups["ici"].append(p)
        return groups

    def _unsaved_prefixes(self) -> tuple[str, ...]:
        """State-dict prefixes left out of checkpoints.

        The intent match's category head when it only shapes training (category-factorised matching uses
        it at inference).
        """
        return () if self.cfg.head.match_categories else ("match.category_head.",)

    # ---------------------------------------------------------------------------------------- forward
    def _run(self, batch: dict) -> dict:
        """Shared forward: returns a dict of internals (instance layout kept for the losses)."""
        dev = next(self.head.parameters()).device
        points = batch[POINTS].to(dev)
        inst = batch[INSTANCE].to(dev)
        valid = inst >= 0
        n = inst.shape[1]
        xyz = normalise_scene(points, valid)  # (S, N, 3)
        raw, tmask = self.text_encoder.raw_features(list(batch[TEXT]))  # (B, L, hidden), (B, L)
        tokens = self.text_encoder.proj(raw)  # (B, L, D)
        if self.cfg.encoder.instance_bounded:
            scene = group_by_instance(inst)
        else:
            scene = group_by_instance(torch.where(valid, 0, -1))
        xyz_e = scene.gather(xyz)
        feats_e = self.point_encoder(xyz_e, scene.mask)  # (Ge, P, D)
        multi_query = batch.get(SCENE_INDEX) is not None
        if self.cfg.encoder.instance_bounded and not multi_query and self.global_fusion is None:
            # the encoder's groups are already the instances (same layout; only padding rows differ, and
            # everything downstream masks them): skip scattering to the scene and gathering back
            ib, xyz_i, feats_i = scene, xyz_e, feats_e
        else:
            feats = scene.scatter(feats_e, n)  # (S, N, D)
            if multi_query:  # one row per query from here on
                idx = batch[SCENE_INDEX].to(dev)
                points, xyz, feats, inst, valid = points[idx], xyz[idx], feats[idx], inst[idx], valid[idx]
            ib = group_by_instance(inst)
            xyz_i, feats_i = ib.gather(xyz), ib.gather(feats)  # (G, P, 3), (G, P, D)
        out = {"ib": ib, "valid": valid, "inst": inst, "tokens": tokens, "tmask": tmask, "n": n}
        if self.ici is not None:
            ici = self.ici(xyz_i, feats_i, ib.mask, tokens[ib.batch], tmask[ib.batch])
            out.update(ici)
            fused_i = ici["fused"]
        else:
            fused = self.global_fusion(feats, tokens, tmask)
            fused_i = ib.gather(fused)
            if self.bcr_grouping is not None:  # cheap; kept in eval mode so validation losses match training
                centres, members, g = self.bcr_grouping(xyz_i, fused_i, ib.mask)
                out.update(centres=centres, members=members, g_hat=g)
        logits_i = self.head(fused_i).squeeze(-1)  # (G, P)
        if self.match is not None:
            emb_i, match_i, text_cat = self.match(raw, tmask, feats_i, ib.gather(points), ib.mask, ib.batch)
            out["match_emb"], out["match_logits"], out["text_category_logits"] = emb_i, match_i, text_cat
            if self.cfg.head.match_instance_level:  # the part map relative to the instance's top point
                logits_i = logits_i - logits_i.masked_fill(~ib.mask, float("-inf")).amax(1, keepdim=True)
            logits_i = logits_i + match_i.unsqueeze(1)
        out["fused_i"] = fused_i
        out["logits_i"] = logits_i
        out["logits"] = ib.scatter(logits_i, n, fill=-30.0)  # (B, N)
        return out

    def _instance_scores(self, out: dict) -> tuple[torch.Tensor, torch.Tensor]:
        """Per-instance scores (G,) from the affordance (or region relevance) inside each instance."""
        ib: InstanceBatch = out["ib"]
        prob_i = torch.sigmoid(out["logits_i"]).masked_fill(~ib.mask, 0.0)
        mode = self.cfg.head.instance_score
        if mode == "max":
            return prob_i.amax(1), prob_i
        if mode == "topk_mean":
            k = max(1, math.ceil(self.cfg.head.topk_fraction * prob_i.shape[1]))
            top = prob_i.topk(k, dim=1).values
            return top.sum(1) / ib.counts.clamp_max(k).clamp_min(1), prob_i
        return torch.sigmoid(out["region_logits"]).amax(1), prob_i

    @staticmethod
    def _scene_layout(ib: InstanceBatch, values: torch.Tensor, bsz: int) -> tuple[torch.Tensor, torch.Tensor]:
        """Per-instance values (G,) -> ids (B, K) padded with -1 and values (B, K) padded with -inf."""
        kmax = int(torch.bincount(ib.batch, minlength=bsz).max())
        ids = torch.full((bsz, kmax), -1, dtype=torch.long, device=values.device)
        vals = values.new_full((bsz, kmax), float("-inf"))
        slot = torch.zeros_like(ib.batch)
        for j in range(1, len(ib.batch)):
            slot[j] = slot[j - 1] + 1 if ib.batch[j] == ib.batch[j - 1] else 0
        ids[ib.batch, slot] = ib.instance_id
        vals = vals.index_put((ib.batch, slot), values)
        return ids, vals

    def _outputs(self, out: dict) -> CompassNetOutput:
        ib: InstanceBatch = out["ib"]
        bsz = out["valid"].shape[0]
        scores, _ = self._instance_scores(out)
        ids, sc = self._scene_layout(ib, scores, bsz)
        prob = torch.sigmoid(out["logits"]) * out["valid"]
        max_aff = prob.amax(1)
        best = ids.gather(1, sc.argmax(1, keepdim=True)).squeeze(1)
        target = torch.where(max_aff >= self.cfg.head.abstain_threshold, best, torch.full_like(best, -1))
        return CompassNetOutput(prob, out["logits"], ids, sc, target, max_aff, best)

    def forward(self, batch: dict) -> tuple[torch.Tensor, dict[str, float]]:
        """Training step: batch with POINTS, INSTANCE, AFFORDANCE, TEXT, TARGET_INSTANCE -> (loss, logs)."""
        out = self._run(batch)
        return self.compute_loss(out, batch)

    @torch.no_grad()
    def predict(self, batch: dict) -> CompassNetOutput:
        """Inference (no BCR, no gradients) on a batch with POINTS, INSTANCE, TEXT."""
        return self._outputs(self._run(batch))

    # ------------------------------------------------------------------------------------------ losses
    def compute_loss(self, out: dict, batch: dict) -> tuple[torch.Tensor, dict[str, float]]:
        """L = L_hm + lambda_grp L_grp + lambda_tg L_tg + lambda_tp L_tp (ARCHITECTURE.md formulas)."""
        cfg = self.cfg
        dev = out["logits"].device
        y = batch[AFFORDANCE].to(dev).float()
        valid = out["valid"]
        y = y * valid
        p = torch.sigmoid(out["logits"])
        l_focal = focal_loss(p, y, valid, cfg.loss.focal_alpha, cfg.loss.focal_gamma)
        l_dice = dice_loss(p, y, valid)
        loss = l_focal + cfg.loss.dice_weight * l_dice
        logs = {"focal": float(l_focal.detach()), "dice": float(l_dice.detach())}
        ib: InstanceBatch = out["ib"]
        y_i = ib.gather(y.unsqueeze(-1)).squeeze(-1) * ib.mask  # (G, P)
        if "members" in out:
            y_bar = torch.gather(y_i, 1, out["members"].flatten(1)).view(out["members"].shape).mean(-1)  # (G,Ng)
        if self.ici is not None and cfg.ici.group_loss and cfg.loss.lambda_grp > 0:
            l_grp = F.binary_cross_entropy_with_logits(out["region_logits"], y_bar)
            loss = loss + cfg.loss.lambda_grp * l_grp
            logs["grp"] = float(l_grp.detach())
        if cfg.loss.lambda_inst > 0:
            l_inst = self._instance_choice_loss(out, batch)
            loss = loss + cfg.loss.lambda_inst * l_inst
            logs["inst"] = float(l_inst.detach())
        if self.match is not None and cfg.loss.lambda_match > 0:
            l_match = self._choice_loss(out["match_logits"], 0.0, out, batch)
            loss = loss + cfg.loss.lambda_match * l_match
            logs["match"] = float(l_match.detach())
        if self.match is not None and cfg.loss.lambda_cat > 0 and (
            batch.get(INSTANCE_CATEGORY) is not None or batch.get(INTENT_CATEGORY) is not None
        ):
            l_cat = self._category_loss(out, batch)
            loss = loss + cfg.loss.lambda_cat * l_cat
            logs["cat"] = float(l_cat.detach())
        if self.bcr is not None:
            t = masked_mean(out["tokens"], out["tmask"])
            a = self.bcr.adapter(t)  # (B, D)
            if cfg.bcr.tg_softmax and cfg.loss.lambda_tg > 0:
                l_tg = self._tg_softmax(self.bcr.to_tg(a)[ib.batch], out["g_hat"], y_bar)
                loss = loss + cfg.loss.lambda_tg * l_tg
                logs["tg"] = float(l_tg.detach())
            if cfg.bcr.tp_hardneg and cfg.loss.lambda_tp > 0:
                fused = ib.scatter(out["fused_i"], out["n"])  # (B, N, D)
                l_tp = self._tp_hardneg(self.bcr.to_tp(a), fused, y, out, batch)
                loss = loss + cfg.loss.lambda_tp * l_tp
                logs["tp"] = float(l_tp.detach())
        logs["loss"] = float(loss.detach())
        return loss, logs

    def _instance_choice_loss(self, out: dict, batch: dict) -> torch.Tensor:
        """Cross-entropy over [instances..., none] of max point logits per instance (see LossConfig)."""
        ib: InstanceBatch = out["ib"]
        inst_logit = out["logits_i"].masked_fill(~ib.mask, float("-inf")).amax(1)  # (G,)
        thr = min(max(self.cfg.head.abstain_threshold, 1e-4), 1 - 1e-4)
        return self._choice_loss(inst_logit, math.log(thr / (1 - thr)), out, batch)

    def _choice_loss(self, inst_logit: torch.Tensor, none_logit: float, out: dict, batch: dict) -> torch.Tensor:
        """Cross-entropy over [instances..., none] of per-instance logits (G,); none has a fixed logit."""
        ib: InstanceBatch = out["ib"]
        bsz = out["valid"].shape[0]
        ids, logits = self._scene_layout(ib, inst_logit, bsz)  # (B, K)
        none = logits.new_full((bsz, 1), none_logit)
        target = batch[TARGET_INSTANCE].to(ids.device).view(-1, 1)
        hit = (ids == target) & (target >= 0)
        label = torch.where(hit.any(1), hit.float().argmax(1), torch.full_like(target[:, 0], ids.shape[1]))
        return F.cross_entropy(torch.cat([logits, none], dim=1), label)

    def _category_loss(self, out: dict, batch: dict) -> torch.Tensor:
        """Object-category cross-entropy on the instance embeddings, plus the intent classifier's.

        The second term (head.match_categories) is on the category each intent asks for. Labels absent
        from the batch are skipped.
        """
        ib: InstanceBatch = out["ib"]
        dev = out["match_emb"].device
        loss = out["match_emb"].sum() * 0.0
        text_logits = out.get("text_category_logits")
        if text_logits is not None and batch.get(INTENT_CATEGORY) is not None:
            want = batch[INTENT_CATEGORY].to(dev)
            if bool((want >= 0).any()):
                loss = loss + F.cross_entropy(text_logits, want, ignore_index=-1)
        if batch.get(INSTANCE_CATEGORY) is None:
            return loss
        cats = batch[INSTANCE_CATEGORY].to(dev)
        if batch.get(SCENE_INDEX) is not None:
            cats = cats[batch[SCENE_INDEX].to(dev)]
        label = cats[ib.batch, ib.instance_id.clamp_max(cats.shape[1] - 1)]
        label = torch.where(ib.instance_id < cats.shape[1], label, torch.full_like(label, -1))
        if not bool((label >= 0).any()):
            return loss
        return loss + F.cross_entropy(self.match.category_head(out["match_emb"]), label, ignore_index=-1)

    def _tg_softmax(self, t_tg: torch.Tensor, g_hat: torch.Tensor, y_bar: torch.Tensor) -> torch.Tensor:
        """TG-Softmax over the regions of each instance with any affordance.

        L_tg = - sum_j p_j log softmax_j(cos(t_tg, z_j) / tau), p_j = y_bar_j^gamma / sum y_bar^gamma.
        t_tg (G, Dc), g_hat (G, Ng, D), y_bar (G, Ng).
        """
        c = self.cfg.bcr
        z = F.normalize(self.bcr.region_proj(g_hat), dim=-1)
        sim = (z * F.normalize(t_tg, dim=-1).unsqueeze(1)).sum(-1) / c.tau  # (G, Ng)
        w = y_bar.clamp_min(0).pow(c.gamma)
        keep = w.sum(1) > 1e-6
        if not bool(keep.any()):
            return sim.sum() * 0.0
        target = w[keep] / w[keep].sum(1, keepdim=True)
        return -(target * F.log_softmax(sim[keep], dim=1)).sum(1).mean()

    def _tp_hardneg(
        self, t_tp: torch.Tensor, fused: torch.Tensor, y: torch.Tensor, out: dict, batch: dict
    ) -> torch.Tensor:
        """TP-HardNeg on positive queries: N+ affordance points vs the smooth-max of N- hard negatives.

        s_hat- = tau_h log sum_j exp(cos(t_tp, f_j-) / tau_h) over wrong-object points and same-object
        non-affordance points; L_tp = mean_i log(1 + exp(m - cos(t_tp, f_i+) + s_hat-)).
        t_tp (B, Dc), fused (B, N, D), y (B, N); out: the forward's internals (valid, inst).
        """
        c = self.cfg.bcr
        dev = fused.device
        valid = out["valid"]
        inst = out["inst"]
        target = batch[TARGET_INSTANCE].to(dev).view(-1, 1)
        pos = valid & (y >= c.pos_threshold)
        low = valid & (y < c.neg_threshold)
        wrong = low & (inst != target)
        same = low & (inst == target)
        use = (target.squeeze(1) >= 0) & pos.any(1) & (wrong | same).any(1)
        if not bool(use.any()):
            return fused.sum() * 0.0

        def pick(m: torch.Tensor, k: int) -> tuple[torch.Tensor, torch.Tensor]:
            score = torch.rand(m.shape, device=dev).masked_fill(~m, -1.0)
            val, idx = score.topk(min(k, m.shape[1]), dim=1)
            return idx, val >= 0

        h = F.normalize(self.bcr.point_proj(fused), dim=-1)  # (B, N, Dc)
        sim = (h * F.normalize(t_tp, dim=-1).unsqueeze(1)).sum(-1)  # (B, N)
        ip, mp = pick(pos, c.num_pos)
        iw, mw = pick(wrong, c.num_neg // 2)
        is_, ms = pick(same, c.num_neg - c.num_neg // 2)
        neg_sim = torch.cat([sim.gather(1, iw), sim.gather(1, is_)], dim=1)
        neg_mask = torch.cat([mw, ms], dim=1)
        s_neg = c.tau_h * torch.logsumexp((neg_sim / c.tau_h).masked_fill(~neg_mask, float("-inf")), dim=1)
        s_neg = torch.where(use, s_neg, torch.zeros_like(s_neg))  # (B,)
        per_pos = F.softplus(c.margin - sim.gather(1, ip) + s_neg.unsqueeze(1))  # (B, N+)
        m = mp & use.unsqueeze(1)
        return (per_pos * m).sum() / m.sum().clamp_min(1)

    def intent_embeddings(self, texts: list[str], batch: int = 256, progress: bool = False) -> torch.Tensor:
        """Frozen sentence embeddings (N, hidden) of N >= 1 texts: what the intent classifier reads.

        Encoded `batch` texts at a time without gradients; `progress` shows a bar (minutes with a base-size
        encoder on a CPU).
        """
        from tqdm import tqdm

        with torch.no_grad():
            rows = [sentence_embedding(*self.text_encoder.raw_features(texts[i : i + batch]))
                    for i in tqdm(range(0, len(texts), batch), disable=not progress, desc="encode intents",
                                  dynamic_ncols=True)]
        return torch.cat(rows)

    def warm_start_intent_classifier(
        self, texts: list[str], labels: list[int], steps: int = 300, lr: float = 1e-2, weight_decay: float = 1e-4,
        batch: int = 256, progress: bool = False, weights: list[float] | None = None,
    ) -> float:
        """Fit head.match_categories' intent classifier to (text, intent_category) pairs.

        Full-batch Adam on the frozen sentence embeddings (the text probe's recipe); labels < 0 are
        skipped. `weights` (one per pair, >= 0) weigh each pair's cross-entropy; None = equal. Works
        while the classifier is frozen for main training (its grads are switched on here only). Returns
        the (weighted) training accuracy. `progress` shows a bar over the encoding, the long part
        (minutes with a base-size encoder on a CPU).
        """
        if self.match is None or not self.cfg.head.match_categories:
            raise ValueError("warm_start_intent_classifier needs head.intent_match and head.match_categories")
        if weights is None:
            weights = [1.0] * len(texts)
        if len(weights) != len(texts) or min(weights, default=0.0) < 0:
            raise ValueError("warm_start_intent_classifier: weights need one value >= 0 per text")
        keep = [(t, y, w) for t, y, w in zip(texts, labels, weights, strict=True) if y >= 0]
        if not keep or sum(w for *_, w in keep) <= 0:
            raise ValueError("warm_start_intent_classifier: no labelled intents")
        unique = sorted({t for t, *_ in keep})
        dev = self.match.bias.device
        emb = dict(zip(unique, self.intent_embeddings(unique, batch, progress).to(dev), strict=True))
        x = torch.stack([emb[t] for t, *_ in keep])
        y = torch.tensor([y for _, y, _ in keep], device=dev)
        w = torch.tensor([w for *_, w in keep], device=dev, dtype=x.dtype)
        w = w / w.sum()
        head = self.match.text_category
        was = [p.requires_grad for p in head.parameters()]
        for p in head.parameters():
            p.requires_grad_(True)
        opt = torch.optim.Adam(head.parameters(), lr, weight_decay=weight_decay)
        with torch.enable_grad():
            for _ in range(steps):
                opt.zero_grad(set_to_none=True)
                (F.cross_entropy(head(x), y, reduction="none") * w).sum().backward()
                opt.step()
        for p, g in zip(head.parameters(), was, strict=True):
            p.requires_grad_(g)
            p.grad = None
        with torch.no_grad():
            return float(((head(x).argmax(-1) == y).to(x.dtype) * w).sum())

    # --------------------------------------------------------------------------------------- save/load
    def inference_state_dict(self) -> dict[str, torch.Tensor]:
        """State dict without a frozen text backbone (reloaded from its own local path)."""
        sd = {k: v for k, v in self.state_dict().items() if not k.startswith(self._unsaved_prefixes())}
        if self.cfg.text.freeze:
            sd = {k: v for k, v in sd.items() if not k.startswith("text_encoder.backbone.")}
        return {k: v.detach().cpu().contiguous() for k, v in sd.items()}

    def save_pretrained(self, directory: str | Path, experiment: ExperimentConfig | None = None) -> Path:
        """Write model.safetensors + config.yaml (the resolved config that rebuilds this model)."""
        from safetensors.torch import save_file

        directory = Path(directory)
        directory.mkdir(parents=True, exist_ok=True)
        experiment = experiment or ExperimentConfig(model=self.cfg)
        save_file(self.inference_state_dict(), str(directory / WEIGHTS_FILE))
        save_config(experiment, directory / CONFIG_FILE)
        return directory

    @classmethod
    def from_pretrained(cls, directory: str | Path, map_location: str = "cpu",
                        text_path: str | Path | None = None) -> CompassNet:
        """Load a directory written by `save_pretrained` (safetensors: no code runs on load).

        text_path: where the text encoder's weights are on this machine, for a checkpoint trained with
        `text.kind: hf` (its config records the training machine's path); None keeps the recorded one.
        """
        import yaml

        directory = Path(directory)
        wfile, cfile = directory / WEIGHTS_FILE, directory / CONFIG_FILE
        if not wfile.is_file() or not cfile.is_file():
            raise ValueError(f"checkpoint dir {directory} needs {WEIGHTS_FILE} and {CONFIG_FILE}")
        exp = config_from_dict(yaml.safe_load(cfile.read_text()))
        if text_path:
            if exp.model.text.kind != "hf":
                raise ValueError(f"checkpoint {directory} reads intents with the packaged all-MiniLM-L6-v2 "
                                 f"(text.kind {exp.model.text.kind!r}); a text encoder path does not apply to it")
            exp.model.text.path = str(text_path)
        if exp.model.text.kind == "hf":
            try:
                resolve_text_path(exp.model.text)
            except ValueError as exc:
                raise ValueError(
                    f"checkpoint {directory} reads intents with the text encoder {Path(exp.model.text.path).name}, "
                    f"not found at {exp.model.text.path}: pass its local directory (text_path; compass-infer and "
                    "compass-eval --text-path; the compassnet node's text_encoder_path parameter)"
                ) from exc
        model = cls(exp.model)
        model.load_weights(directory, map_location)
        model.experiment = exp
        return model.eval()

    def load_weights(self, directory: str | Path, map_location: str = "cpu") -> None:
        """Load `save_pretrained`'s weights into this model, built from a matching config.

        Only a frozen text backbone and the training-only modules may be absent from the file.
        """
        from safetensors.torch import load_file

        wfile = Path(directory) / WEIGHTS_FILE
        missing, unexpected = self.load_state_dict(load_file(str(wfile), device=map_location), strict=False)
        missing = [
            k
            for k in missing
            if not (self.cfg.text.freeze and k.startswith("text_encoder.backbone."))
            and not k.startswith(self._unsaved_prefixes())  # training only, never saved
        ]
        if missing or unexpected:
            raise ValueError(
                f"checkpoint {wfile} does not match its config: missing {missing}, unexpected {unexpected}"
            )
