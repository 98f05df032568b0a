#!/usr/bin/python3
"""tools/reference/release_velocity.py — the release's flow-matching velocity network (release class
InterhumanFlow_BPS_DualDisc, docs/RELEASE_NETWORKS.md §1.1, §1.3, §1.4): module tree, state_dict keys and
shapes exactly the release's, every size configurable (VelocityConfig) so that reduced test models exist.

Part of the PyTorch reference of the release (release_models.py imports every module).
"""
import dataclasses
import math
from typing import Optional

import numpy as np
import torch
import torch.nn as nn

from release_layers import (FEATURE_DIM, HALPE_BEGIN, HALPE_DIM, NUM_HANDS, NUM_PERSONS, OBJECT_POSE_DIM, POSE_DIM,
                            SHAPE_DIM, TRANS_BEGIN, TRANS_DIM, object_pose_feature, rotation_6d_to_matrix)


@dataclasses.dataclass(frozen=True)
class VelocityConfig:
    d_model: int = 512           # latent width of the motion tokens, the AdaLN embedding and the object tokens
    num_heads: int = 8
    num_layers: int = 8          # TransformerBlocks
    ff_size: int = 1024          # FFN hidden width
    cond_dim: int = 256          # width of project / bps_project / contact_project and of cond
    time_fourier_dim: int = 256  # SinusoidalPosEmb width (half sines, half cosines)
    bps_dim: int = 1024
    max_len: int = 5000          # rows of sequence_pos_encoder.pe
    layer_norm_eps: float = 1e-5     # affine LayerNorms (project, heads, ...)
    adaln_eps: float = 1e-6          # AdaLN's non-affine LayerNorm
    dropout: float = 0.1             # only active in train mode; every use here is eval()


FULL_VELOCITY = VelocityConfig()
REDUCED_VELOCITY = VelocityConfig(d_model=64, num_heads=4, num_layers=2, ff_size=128, cond_dim=32,
                                  time_fourier_dim=32)


def sinusoidal_position_table(max_len: int, d_model: int) -> torch.Tensor:
    """sequence_pos_encoder.pe (max_len, d_model), float32, interleaved: pe[p, 2i] = sin(p·f_i),
    pe[p, 2i+1] = cos(p·f_i), f_i = exp(2i · (−ln 10000 / d)) (§1.4.3)."""
    position = torch.arange(0, max_len, dtype=torch.float32)[:, None]                  # (max_len, 1)
    freq = torch.exp(torch.arange(0, d_model, 2).float() * (-np.log(10000.0) / d_model))  # (d/2,)
    pe = torch.zeros(max_len, d_model)
    pe[:, 0::2] = torch.sin(position * freq)
    pe[:, 1::2] = torch.cos(position * freq)
    return pe


class SinusoidalTimeEmbedding(nn.Module):
    """t (B,) → (B, dim) = [sin(t·f), cos(t·f)], f_i = exp(−i·ln 10000/(half − 1)), float32 (§1.4.4)."""

    def __init__(self, dim: int):
        super().__init__()
        self.dim = dim

    def forward(self, t: torch.Tensor) -> torch.Tensor:
        half = self.dim // 2
        step = math.log(10000) / (half - 1)
        freq = torch.exp(torch.arange(half, device=t.device) * -step)   # (half,)
        angle = t[:, None] * freq[None, :]                               # (B, half)
        return torch.cat((angle.sin(), angle.cos()), dim=-1)


class PositionalEncoding(nn.Module):
    """Holds the `pe` buffer (key sequence_pos_encoder.pe) and adds pe[:T] to (B, T, D) tokens."""

    def __init__(self, d_model: int, max_len: int):
        super().__init__()
        self.dropout = nn.Dropout(p=0.0)
        self.register_buffer("pe", sinusoidal_position_table(max_len, d_model))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.dropout(x + self.pe[: x.shape[1], :][None])


class AdaLN(nn.Module):
    """[scale | shift] = Linear(SiLU(emb)); h = LN_{no affine}(h)·(1 + scale) + shift."""

    def __init__(self, d: int, eps: float):
        super().__init__()
        self.emb_layers = nn.Sequential(nn.SiLU(), nn.Linear(d, 2 * d))
        self.norm = nn.LayerNorm(d, elementwise_affine=False, eps=eps)

    def forward(self, h: torch.Tensor, emb: torch.Tensor) -> torch.Tensor:
        scale, shift = torch.chunk(self.emb_layers(emb), 2, dim=-1)   # scale first, then shift
        return self.norm(h) * (1 + scale) + shift


def _release_attention(d: int, heads: int, dropout: float) -> nn.MultiheadAttention:
    # add_zero_attn: one all-zero key/value appended after the in-projection (softmax over T+1 logits).
    return nn.MultiheadAttention(d, heads, dropout=dropout, batch_first=True, add_zero_attn=True)


class SelfAttentionBlock(nn.Module):
    def __init__(self, cfg: VelocityConfig):
        super().__init__()
        self.norm = AdaLN(cfg.d_model, cfg.adaln_eps)
        self.attention = _release_attention(cfg.d_model, cfg.num_heads, cfg.dropout)

    def forward(self, x: torch.Tensor, emb: torch.Tensor) -> torch.Tensor:
        a = self.norm(x, emb)
        return self.attention(a, a, a, need_weights=False)[0]


class CrossAttentionBlock(nn.Module):
    """Query AdaLN_norm(x); key = value = AdaLN_xf_norm(other) with the same per-frame embedding."""

    def __init__(self, cfg: VelocityConfig):
        super().__init__()
        self.norm = AdaLN(cfg.d_model, cfg.adaln_eps)
        self.xf_norm = AdaLN(cfg.d_model, cfg.adaln_eps)
        self.attention = _release_attention(cfg.d_model, cfg.num_heads, cfg.dropout)

    def forward(self, x: torch.Tensor, other: torch.Tensor, emb: torch.Tensor) -> torch.Tensor:
        q = self.norm(x, emb)
        kv = self.xf_norm(other, emb)
        return self.attention(q, kv, kv, need_weights=False)[0]


class FeedForwardBlock(nn.Module):
    """linear2(Dropout(GELU(linear1(AdaLN(x))))) with the exact (erf) GELU."""

    def __init__(self, cfg: VelocityConfig):
        super().__init__()
        self.norm = AdaLN(cfg.d_model, cfg.adaln_eps)
        self.linear1 = nn.Linear(cfg.d_model, cfg.ff_size)
        self.linear2 = nn.Linear(cfg.ff_size, cfg.d_model)
        self.activation = nn.GELU()
        self.dropout = nn.Dropout(cfg.dropout)

    def forward(self, x: torch.Tensor, emb: torch.Tensor) -> torch.Tensor:
        return self.linear2(self.dropout(self.activation(self.linear1(self.norm(x, emb)))))


class TransformerBlock(nn.Module):
    """h1 = SA(x) + x; h2 = CA(h1, other) + h1; h2 = h2 + OCA(h2, obj); out = FFN(h2) + h2."""

    def __init__(self, cfg: VelocityConfig):
        super().__init__()
        self.sa_block = SelfAttentionBlock(cfg)
        self.ca_block = CrossAttentionBlock(cfg)
        self.object_ca_block = CrossAttentionBlock(cfg)
        self.ffn = FeedForwardBlock(cfg)

    def forward(self, x, other, emb, obj_tokens):
        h1 = self.sa_block(x, emb) + x
        h2 = self.ca_block(h1, other, emb) + h1
        h2 = h2 + self.object_ca_block(h2, obj_tokens, emb)
        return self.ffn(h2, emb) + h2


class FinalLayer(nn.Module):
    """`out.linear` of the release: present in the state_dict, never used in the forward (§1.1)."""

    def __init__(self, d: int, out_dim: int):
        super().__init__()
        self.linear = nn.Linear(d, out_dim)


def _ln_linear(width_in: int, width_out: int, eps: float) -> nn.Sequential:
    return nn.Sequential(nn.LayerNorm(width_in, eps=eps), nn.Linear(width_in, width_out))


class VelocityTransformer(nn.Module):
    """The release's velocity network (module tree and keys of InterhumanFlow_BPS_DualDisc, smpl=None)."""

    def __init__(self, cfg: VelocityConfig = FULL_VELOCITY,
                 global_mean: Optional[torch.Tensor] = None, global_std: Optional[torch.Tensor] = None):
        super().__init__()
        self.cfg = cfg
        d, c = cfg.d_model, cfg.cond_dim
        mean = torch.zeros(FEATURE_DIM) if global_mean is None else torch.as_tensor(global_mean).float()
        std = torch.ones(FEATURE_DIM) if global_std is None else torch.as_tensor(global_std).float()
        self.register_buffer("global_mean", mean.clone())   # (235,)
        self.register_buffer("global_std", std.clone())     # (235,)
        self.sequence_pos_encoder = PositionalEncoding(d, cfg.max_len)
        self.time_mlp = nn.Sequential(SinusoidalTimeEmbedding(cfg.time_fourier_dim),
                                      nn.Linear(cfg.time_fourier_dim, d), nn.GELU(), nn.Linear(d, d))
        self.motion_embed = nn.Linear(FEATURE_DIM + 3, d)
        self.cond_fusion = nn.Linear(3 * c, c)
        self.feature_embed = nn.Linear(c, d)
        self.blocks = nn.ModuleList([TransformerBlock(cfg) for _ in range(cfg.num_layers)])
        self.out = FinalLayer(d, FEATURE_DIM)
        eps = cfg.layer_norm_eps
        contact_cond_dim = NUM_PERSONS * NUM_HANDS * 4                     # 12 points + 4 validities
        object_cond_dim = OBJECT_POSE_DIM + cfg.bps_dim + NUM_PERSONS * NUM_HANDS * 7   # 1064 at full size
        self.project = _ln_linear(OBJECT_POSE_DIM, c, eps)
        self.bps_project = _ln_linear(cfg.bps_dim, c, eps)
        self.contact_project = _ln_linear(contact_cond_dim, c, eps)
        self.object_feature_proj = nn.Sequential(nn.LayerNorm(object_cond_dim, eps=eps),
                                                 nn.Linear(object_cond_dim, d), nn.GELU(), nn.Linear(d, d))
        self.head = _ln_linear(d, POSE_DIM, eps)
        self.cam_head = _ln_linear(d, TRANS_DIM, eps)
        self.shape_head = _ln_linear(d, SHAPE_DIM, eps)
        self.joints_head = _ln_linear(d, HALPE_DIM, eps)

    # -- §1.3: conditioning, computed once per window ------------------------------------------------------
    def condition_process(self, obj_pose, obj_bps, contact_points, contact_valid, contact_normals=None):
        """obj_pose (B,T,4,4); obj_bps (B,1024) or (B,T,1024); contact_points (B,T,2,2,3);
        contact_valid (B,T,2,2) (probabilities); contact_normals (B,T,2,2,3) or None (zeros, as the demo).
        Returns cond (B,T,cond_dim) and the object tokens (B,T,d_model)."""
        B, T = obj_pose.shape[:2]
        pose12 = object_pose_feature(obj_pose)                                       # (B,T,12)
        bps = obj_bps if obj_bps.dim() == 3 else obj_bps[:, None, :].expand(B, T, obj_bps.shape[-1])  # (B,T,1024)
        points = contact_points.reshape(B, T, -1)                                    # (B,T,12) (agent, hand, xyz)
        valid = contact_valid.float().reshape(B, T, -1)                              # (B,T,4)
        normals = (torch.zeros_like(points) if contact_normals is None
                   else contact_normals.reshape(B, T, -1))                           # (B,T,12)
        traj = self.project(pose12)                                                  # (B,T,c)
        bps_c = self.bps_project(bps)                                                # (B,T,c)
        con = self.contact_project(torch.cat([points, valid], dim=-1))               # (B,T,c)
        cond = self.cond_fusion(torch.cat([traj, bps_c, con], dim=-1))               # (B,T,c)
        obj_tokens = self.object_feature_proj(torch.cat([pose12, bps, points, normals, valid], dim=-1))  # (B,T,d)
        return cond, obj_tokens

    def object_in_root_frame(self, x_person, obj_pose):
        """x_person (B,T,235) normalised → rel (B,T,3) = Rᵀ(obj translation − transl), de-normalised (§1.4.2)."""
        mean, std = self.global_mean, self.global_std
        transl = x_person[..., TRANS_BEGIN:HALPE_BEGIN] * std[TRANS_BEGIN:HALPE_BEGIN] + mean[TRANS_BEGIN:HALPE_BEGIN]
        root = rotation_6d_to_matrix(x_person[..., :6] * std[:6] + mean[:6])        # (B,T,3,3)
        offset = (obj_pose[..., :3, 3] - transl)[..., None]                          # (B,T,3,1)
        return torch.matmul(root.transpose(-1, -2), offset)[..., 0]

    def time_embedding(self, t):
        return self.time_mlp(t.reshape(-1))                                          # (B, d)

    # -- §1.4: one evaluation ------------------------------------------------------------------------------
    def inference(self, x, t, cond, obj_tokens, obj_pose):
        """x (B,T,2,235) normalised state; t (B,) flow time; → velocity (B,T,2,235), normalised."""
        B, T, A, _ = x.shape
        emb = self.time_embedding(t)[:, None, :] + self.feature_embed(cond)          # (B,T,d)
        tokens = []
        for p in range(A):
            xp = x[:, :, p]                                                          # (B,T,235)
            rel = self.object_in_root_frame(xp, obj_pose)                            # (B,T,3)
            tokens.append(self.sequence_pos_encoder(self.motion_embed(torch.cat([xp, rel], dim=-1))))  # (B,T,d)
        h_a, h_b = tokens
        for block in self.blocks:
            # both persons from the previous values, shared weights (§1.4.6)
            h_a, h_b = block(h_a, h_b, emb, obj_tokens), block(h_b, h_a, emb, obj_tokens)
        f = torch.stack([h_a, h_b], dim=2).reshape(B * T * A, -1)                   # (B·T·A, d), (b,t,agent)
        out = torch.cat([self.head(f), self.shape_head(f), self.cam_head(f), self.joints_head(f)], dim=1)
        return out.reshape(B, T, A, FEATURE_DIM)

    forward = inference
