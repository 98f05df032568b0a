#!/usr/bin/python3
"""tools/reference/release_models.py — PyTorch reference of the public StaCOM release's networks and sampler.

The modules below have exactly the module tree, state_dict key names and shapes of the release
(boycehbz/StaCOM 8d00563, facts in ../shared/RELEASE_ARCHITECTURE.md §1–5), so that a release
checkpoint loads 1:1 and so that the C++ engine can be compared against PyTorch's own modules
(nn.Linear, nn.LayerNorm, nn.MultiheadAttention, nn.TransformerEncoderLayer, F.gelu, autograd).
They are written from the architecture description, not copied from the release.

  VelocityTransformer       the flow-matching velocity network (release class InterhumanFlow_BPS_DualDisc)
  ContactPointGenerator     the contact-point regressor (release class contact_point_generator)
  AMPDiscriminator          the per-joint body-pose discriminator
  InteractionAMPDiscriminator  the two-person interaction discriminator
  guided_sample             the release's guided Euler sampler (§1.5), with injectable x0 and a pluggable
                            body-keypoint function for the contact loss

Every size is configurable (VelocityConfig, ContactConfig, ...) so that REDUCED models with the same key
names exist for fast tests; the 235-d per-person feature layout is fixed.

Self-test (checks every key and shape against the release's listing):
    /usr/bin/python3 tools/reference/release_models.py --self-test [--listing ../shared/RELEASE_STATE_DICT.txt]
Comparison with the release's own classes (a checkout of boycehbz/StaCOM, imported at run time):
    /usr/bin/python3 tools/reference/release_models.py --compare-release PATH/TO/StaCOM [--steps 30]
"""
import argparse
import dataclasses
import math
import pathlib
import sys
from typing import Callable, Dict, List, Optional

import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F

HERE = pathlib.Path(__file__).resolve().parent
REPO = HERE.parent.parent

# ---------------------------------------------------------------------------------------------------------
# The 235-d per-person feature vector (RELEASE_ARCHITECTURE.md §1.2)
# ---------------------------------------------------------------------------------------------------------
POSE_DIM = 144          # 24 SMPL joints × 6D (first two rows of each rotation matrix)
SHAPE_DIM = 10          # betas
TRANS_DIM = 3           # SMPL-X transl, world
HALPE_DIM = 78          # 26 Halpe keypoints × xyz, world
FEATURE_DIM = POSE_DIM + SHAPE_DIM + TRANS_DIM + HALPE_DIM  # 235
SHAPE_BEGIN = POSE_DIM                  # 144
TRANS_BEGIN = POSE_DIM + SHAPE_DIM      # 154
HALPE_BEGIN = TRANS_BEGIN + TRANS_DIM   # 157
NUM_PERSONS = 2
NUM_HANDS = 2
OBJECT_POSE_DIM = 12    # rotation (9, row-major) + translation (3)

# Halpe-26 wrist indices (RELEASE_ARCHITECTURE.md §6): 9 = LWrist, 10 = RWrist.
HALPE_LEFT_WRIST = 9
HALPE_RIGHT_WRIST = 10

# Body-discriminator joint weights (§4): 16 ones, 1.5 at 16..19, 2.0 at 20, 1.0 at 21 (the release sets
# 20 and 21 to 2.0 and then overwrites the last entry with 1.0); they sum to 25.
BODY_DISC_JOINT_WEIGHTS = [1.0] * 16 + [1.5] * 4 + [2.0, 1.0]


# ---------------------------------------------------------------------------------------------------------
# Configurations
# ---------------------------------------------------------------------------------------------------------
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


@dataclasses.dataclass(frozen=True)
class ContactConfig:
    hidden_dim: int = 256
    num_heads: int = 8
    num_layers: int = 4
    ff_size: int = 1024
    point_feat_dim: int = 128
    point_input_dim: int = 7     # world xyz, local normal, affordance score
    bps_dim: int = 1024
    layer_norm_eps: float = 1e-5
    dropout: float = 0.1


@dataclasses.dataclass(frozen=True)
class BodyDiscConfig:
    num_joints: int = 21
    channels: int = 32
    hidden_dim: int = 1024


@dataclasses.dataclass(frozen=True)
class InteractionDiscConfig:
    input_dim: int = 404         # 2 × (21·9 rotation entries + 10 betas + 3 transl)
    hidden1: int = 512
    hidden2: int = 256
    negative_slope: float = 0.2


FULL_VELOCITY = VelocityConfig()
REDUCED_VELOCITY = VelocityConfig(d_model=64, num_heads=4, num_layers=2, ff_size=128, cond_dim=32,
                                  time_fourier_dim=32)
FULL_CONTACT = ContactConfig()
REDUCED_CONTACT = ContactConfig(hidden_dim=32, num_heads=4, num_layers=2, ff_size=64, point_feat_dim=16)
FULL_BODY_DISC = BodyDiscConfig()
REDUCED_BODY_DISC = BodyDiscConfig(channels=8, hidden_dim=64)
FULL_INTERACTION_DISC = InteractionDiscConfig()
REDUCED_INTERACTION_DISC = InteractionDiscConfig(hidden1=64, hidden2=32)


# ---------------------------------------------------------------------------------------------------------
# Rotations (pytorch3d conventions, RELEASE_ARCHITECTURE.md §5; DESIGN.md §3: 6D = first two ROWS)
# ---------------------------------------------------------------------------------------------------------
def rotation_6d_to_matrix(d6: torch.Tensor) -> torch.Tensor:
    """(..., 6) → (..., 3, 3): Gram–Schmidt on the two rows, third row b1 × b2, stacked as rows."""
    a1, a2 = d6[..., :3], d6[..., 3:6]
    b1 = F.normalize(a1, dim=-1)                       # F.normalize's eps is 1e-12 as in the release
    b2 = F.normalize(a2 - (b1 * a2).sum(-1, keepdim=True) * b1, dim=-1)
    b3 = torch.cross(b1, b2, dim=-1)
    return torch.stack((b1, b2, b3), dim=-2)


def matrix_to_rotation_6d(m: torch.Tensor) -> torch.Tensor:
    """(..., 3, 3) → (..., 6): the first two rows."""
    return m[..., :2, :].reshape(*m.shape[:-2], 6)


def _sqrt_positive_part(x: torch.Tensor) -> torch.Tensor:
    # sqrt(max(0, x)) with a zero (sub)gradient where x <= 0, as the old pytorch3d helper the release uses.
    positive = x > 0
    return torch.where(positive, torch.sqrt(torch.where(positive, x, torch.ones_like(x))), torch.zeros_like(x))


def matrix_to_quaternion(m: torch.Tensor) -> torch.Tensor:
    """(..., 3, 3) → (..., 4) real part first: the four candidates of the old pytorch3d method, the one
    with the largest |q_i| picked, denominators floored at 0.1, no sign standardisation (§5)."""
    m00, m01, m02 = m[..., 0, 0], m[..., 0, 1], m[..., 0, 2]
    m10, m11, m12 = m[..., 1, 0], m[..., 1, 1], m[..., 1, 2]
    m20, m21, m22 = m[..., 2, 0], m[..., 2, 1], m[..., 2, 2]
    # q_abs: (..., 4) = 2·|q_r|, 2·|q_i|, 2·|q_j|, 2·|q_k|
    q_abs = _sqrt_positive_part(torch.stack([1.0 + m00 + m11 + m22, 1.0 + m00 - m11 - m22,
                                             1.0 - m00 + m11 - m22, 1.0 - m00 - m11 + m22], dim=-1))
    # candidates: (..., 4, 4); row i is the quaternion multiplied by 4·q_i² / (2·q_abs_i)
    candidates = torch.stack([
        torch.stack([q_abs[..., 0] ** 2, m21 - m12, m02 - m20, m10 - m01], dim=-1),
        torch.stack([m21 - m12, q_abs[..., 1] ** 2, m10 + m01, m02 + m20], dim=-1),
        torch.stack([m02 - m20, m10 + m01, q_abs[..., 2] ** 2, m12 + m21], dim=-1),
        torch.stack([m10 - m01, m20 + m02, m21 + m12, q_abs[..., 3] ** 2], dim=-1),
    ], dim=-2)
    candidates = candidates / (2.0 * q_abs[..., None].clamp_min(0.1))
    best = q_abs.argmax(dim=-1)                        # (...,) best-conditioned candidate
    index = best[..., None, None].expand(*best.shape, 1, 4)
    return torch.gather(candidates, -2, index).squeeze(-2)


def quaternion_to_axis_angle(q: torch.Tensor) -> torch.Tensor:
    """(..., 4) → (..., 3): angle from atan2, series 1/2 − θ²/48 for sin(θ/2)/θ when |θ| < 1e-6."""
    norms = torch.norm(q[..., 1:], p=2, dim=-1, keepdim=True)
    half_angles = torch.atan2(norms, q[..., :1])
    angles = 2.0 * half_angles
    small = angles.abs() < 1e-6
    safe_angles = torch.where(small, torch.ones_like(angles), angles)   # keeps NaN out of the unused branch
    ratio = torch.where(small, 0.5 - angles * angles / 48.0, torch.sin(half_angles) / safe_angles)
    return q[..., 1:] / ratio


def matrix_to_axis_angle(m: torch.Tensor) -> torch.Tensor:
    return quaternion_to_axis_angle(matrix_to_quaternion(m))


def object_pose_feature(obj_pose: torch.Tensor) -> torch.Tensor:
    """obj_pose (B, T, 4, 4) → pose12 (B, T, 12) = [R row-major (9), translation (3)] (§1.3)."""
    rot = obj_pose[..., :3, :3].reshape(*obj_pose.shape[:-2], 9)
    return torch.cat([rot, obj_pose[..., :3, 3]], dim=-1)


# ---------------------------------------------------------------------------------------------------------
# Velocity transformer (§1.1, §1.3, §1.4)
# ---------------------------------------------------------------------------------------------------------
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


# ---------------------------------------------------------------------------------------------------------
# Contact-point regressor (§2)
# ---------------------------------------------------------------------------------------------------------
class ContactPointGenerator(nn.Module):
    def __init__(self, cfg: ContactConfig = FULL_CONTACT):
        super().__init__()
        self.cfg = cfg
        h, pf, eps = cfg.hidden_dim, cfg.point_feat_dim, cfg.layer_norm_eps
        self.pose_proj = nn.Sequential(nn.LayerNorm(OBJECT_POSE_DIM, eps=eps), nn.Linear(OBJECT_POSE_DIM, h), nn.GELU())
        self.bps_proj = nn.Sequential(nn.LayerNorm(cfg.bps_dim, eps=eps), nn.Linear(cfg.bps_dim, h), nn.GELU())
        self.point_mlp = nn.Sequential(nn.Linear(cfg.point_input_dim, pf), nn.GELU(), nn.Linear(pf, pf), nn.GELU())
        self.affordance_embed = nn.Sequential(nn.Linear(1, pf), nn.GELU())
        self.affordance_context = nn.Sequential(nn.Linear(pf, h), nn.GELU())
        layer = nn.TransformerEncoderLayer(d_model=h, nhead=cfg.num_heads, dim_feedforward=cfg.ff_size,
                                           dropout=cfg.dropout, activation="gelu", batch_first=True,
                                           norm_first=False, layer_norm_eps=eps)
        self.temporal_encoder = nn.TransformerEncoder(layer, num_layers=cfg.num_layers, enable_nested_tensor=False)
        self.query_embed = nn.Parameter(torch.zeros(NUM_PERSONS * NUM_HANDS, h))
        self.query_mlp = nn.Sequential(nn.Linear(2 * h, h), nn.GELU(), nn.Linear(h, h), nn.GELU())
        self.point_head = nn.Linear(h, 3)
        self.valid_head = nn.Linear(h, 1)

    def forward(self, obj_bps, obj_pose, obj_points):
        """obj_bps (B,T,1024) or (B,1024); obj_pose (B,T,4,4); obj_points (B,T,N,7).
        Returns points (B,T,2,2,3) and logits (B,T,2,2); query index = person·2 + hand."""
        B, T = obj_pose.shape[:2]
        bps = obj_bps if obj_bps.dim() == 3 else obj_bps[:, None, :].expand(B, T, obj_bps.shape[-1])
        frame_cond = self.pose_proj(object_pose_feature(obj_pose)) + self.bps_proj(bps)   # (B,T,h)
        affordance = obj_points[..., 6].clamp(0.0, 1.0)                                    # (B,T,N)
        point_feat = self.point_mlp(obj_points) + self.affordance_embed(affordance[..., None])  # (B,T,N,pf)
        weights = affordance / (affordance.sum(dim=2, keepdim=True) + 1e-6)                # (B,T,N)
        context = self.affordance_context((point_feat * weights[..., None]).sum(dim=2))    # (B,T,h)
        encoded = self.temporal_encoder(frame_cond + context)                              # (B,T,h), no PE, no mask
        Q = NUM_PERSONS * NUM_HANDS
        queries = self.query_embed[None, None].expand(B, T, Q, -1)                         # (B,T,4,h)
        q = self.query_mlp(torch.cat([encoded[:, :, None].expand(-1, -1, Q, -1), queries], dim=-1))  # (B,T,4,h)
        points = self.point_head(q).reshape(B, T, NUM_PERSONS, NUM_HANDS, 3)
        logits = self.valid_head(q).reshape(B, T, NUM_PERSONS, NUM_HANDS)
        return points, logits


def build_obj_points(obj_pose, surface_points, surface_normals, affordance):
    """The contact model's per-frame point input as the release demo builds it (§3):
    obj_pose (B,T,4,4), surface_points (N,3) and surface_normals (N,3) in the object frame, affordance (N,)
    → (B,T,N,7) = [world xyz (M·[p;1]), local normal (never rotated), score]."""
    B, T = obj_pose.shape[:2]
    N = surface_points.shape[0]
    homog = torch.cat([surface_points, torch.ones(N, 1, dtype=surface_points.dtype)], dim=1)  # (N,4)
    world = torch.matmul(obj_pose, homog.T)[..., :3, :].transpose(-1, -2)                     # (B,T,N,3)
    normals = surface_normals[None, None].expand(B, T, N, 3)
    scores = affordance[None, None, :, None].expand(B, T, N, 1)
    return torch.cat([world, normals, scores], dim=-1)


# ---------------------------------------------------------------------------------------------------------
# Discriminators (§4)
# ---------------------------------------------------------------------------------------------------------
class AMPDiscriminator(nn.Module):
    """Input 21 body rotation matrices (SMPL joints 1..21, row-major) → 21 per-joint logits + 1 global logit."""

    def __init__(self, cfg: BodyDiscConfig = FULL_BODY_DISC):
        super().__init__()
        self.cfg = cfg
        J, C = cfg.num_joints, cfg.channels
        self.D_conv1 = nn.Conv2d(9, C, kernel_size=1)
        self.D_conv2 = nn.Conv2d(C, C, kernel_size=1)
        self.pose_out = nn.ModuleList([nn.Linear(C, 1) for _ in range(J)])
        self.D_alljoints_fc1 = nn.Linear(C * J, cfg.hidden_dim)
        self.D_alljoints_fc2 = nn.Linear(cfg.hidden_dim, cfg.hidden_dim)
        self.D_alljoints_out = nn.Linear(cfg.hidden_dim, 1)

    def forward(self, rotmats):
        """rotmats (N,21,3,3) or (N,21,9) → logits (N,22)."""
        J = self.cfg.num_joints
        h = rotmats.reshape(-1, J, 1, 9).permute(0, 3, 1, 2)         # (N,9,21,1)
        h = F.relu(self.D_conv2(F.relu(self.D_conv1(h))))           # (N,C,21,1)
        per_joint = torch.cat([self.pose_out[j](h[:, :, j, 0]) for j in range(J)], dim=1)   # (N,21)
        flat = h.reshape(h.shape[0], -1)                            # (N, C·21), channel-major (c·21 + j)
        g = F.relu(self.D_alljoints_fc2(F.relu(self.D_alljoints_fc1(flat))))
        return torch.cat([per_joint, self.D_alljoints_out(g)], dim=1)   # (N,22)

    def score(self, rotmats):
        """s = Σ_j w_j·logit_j / Σ w (Σ w = 25): (N,)."""
        w = torch.tensor(BODY_DISC_JOINT_WEIGHTS, dtype=rotmats.dtype)
        return (self.forward(rotmats) * w).sum(dim=1) / w.sum()

    def log_d(self, rotmats):
        """log D = log σ(s): (N,)."""
        return F.logsigmoid(self.score(rotmats))


class InteractionAMPDiscriminator(nn.Module):
    def __init__(self, cfg: InteractionDiscConfig = FULL_INTERACTION_DISC):
        super().__init__()
        self.cfg = cfg
        self.net = nn.Sequential(nn.Linear(cfg.input_dim, cfg.hidden1), nn.LeakyReLU(cfg.negative_slope),
                                 nn.Linear(cfg.hidden1, cfg.hidden2), nn.LeakyReLU(cfg.negative_slope),
                                 nn.Linear(cfg.hidden2, 1))

    def forward(self, features):
        """features (N,404) → logit (N,1)."""
        return self.net(features)

    def log_d(self, features):
        return F.logsigmoid(self.forward(features)[:, 0])


def interaction_features(rot_a, betas_a, transl_a, rot_b, betas_b, transl_b):
    """Per-frame pair feature (§4, loss_func.py:Interact_AMP_Loss): [p0: 21×9 rotations, betas, transl | p1]."""
    n = rot_a.shape[0]
    return torch.cat([rot_a.reshape(n, -1), betas_a, transl_a, rot_b.reshape(n, -1), betas_b, transl_b], dim=-1)


# ---------------------------------------------------------------------------------------------------------
# The guided sampler (§1.5)
# ---------------------------------------------------------------------------------------------------------
def contact_gradient_mask(dtype=torch.bool) -> torch.Tensor:
    """(235,) mask of the dims the release keeps in the contact gradient: root 6D dims 0,1; all 6 dims of the
    torso joints 3,6,9,12 and the arm joints 13,14,16..23; transl x,y (154,155). Everything else is zeroed."""
    keep = torch.zeros(FEATURE_DIM, dtype=torch.bool)
    keep[0:2] = True
    for j in [3, 6, 9, 12] + [13, 14, 16, 17, 18, 19, 20, 21, 22, 23]:
        keep[j * 6:(j + 1) * 6] = True
    keep[TRANS_BEGIN] = True
    keep[TRANS_BEGIN + 1] = True
    return keep.to(dtype)


def hand_keypoint_indices(release_hand_order: bool) -> List[int]:
    """Halpe index of hand slot 0 and 1. Storage is [left, right] (DESIGN.md §3): by default slot 0 is the left
    wrist (Halpe 9); the release's inference pulls the right wrist (Halpe 10) to slot 0 (§7.10)."""
    if release_hand_order:
        return [HALPE_RIGHT_WRIST, HALPE_LEFT_WRIST]
    return [HALPE_LEFT_WRIST, HALPE_RIGHT_WRIST]


# keypoints_fn(pose, betas, transl) → (N, 26, 3) Halpe keypoints in world space.
#   pose: (N, 22, 3) axis-angle (global orient + 21 body joints; SMPL joints 22/23 are dropped as the release
#   does) when pose_format == "axis_angle", or (N, 22, 3, 3) rotation matrices when pose_format == "rotmat".
KeypointsFn = Callable[[torch.Tensor, torch.Tensor, torch.Tensor], torch.Tensor]


def contact_loss(x, model, contact_points, contact_valid, keypoints_fn: KeypointsFn, release_hand_order=False,
                 pose_format="axis_angle"):
    """L_c summed over samples of the per-sample release loss (so each sample's gradient is its own, DESIGN.md §3).
    x (B,T,2,235) normalised; contact_points (B,T,2,2,3) world; contact_valid (B,T,2,2) soft weights."""
    B, T, A, _ = x.shape
    mean, std = model.global_mean, model.global_std
    pose6d = x[..., :POSE_DIM] * std[:POSE_DIM] + mean[:POSE_DIM]                   # (B,T,A,144) de-normalised
    rotmats = rotation_6d_to_matrix(pose6d.reshape(-1, 24, 6))[:, :22]              # (BTA,22,3,3)
    betas = x[..., SHAPE_BEGIN:TRANS_BEGIN].reshape(-1, SHAPE_DIM)                  # raw NORMALISED betas (§7.11)
    transl = (x[..., TRANS_BEGIN:HALPE_BEGIN] * std[TRANS_BEGIN:HALPE_BEGIN]
              + mean[TRANS_BEGIN:HALPE_BEGIN]).reshape(-1, 3)                       # (BTA,3) de-normalised
    pose = matrix_to_axis_angle(rotmats) if pose_format == "axis_angle" else rotmats
    keypoints = keypoints_fn(pose, betas, transl).reshape(B, T, A, -1, 3)           # (B,T,A,26,3)
    hands = keypoints[..., hand_keypoint_indices(release_hand_order), :]           # (B,T,A,2,3)
    w = contact_valid.reshape(B, T, A, NUM_HANDS).to(x.dtype)
    sq = ((hands - contact_points.reshape(B, T, A, NUM_HANDS, 3)) ** 2).sum(-1)     # (B,T,A,2)
    weight_sum = w.sum(-1)                                                          # (B,T,A)
    per_instance = (sq * w).sum(-1) / weight_sum.clamp_min(1e-6)
    active = (weight_sum > 0).to(x.dtype)
    per_sample = (per_instance * active).sum(dim=(1, 2)) / active.sum(dim=(1, 2)).clamp_min(1.0)   # (B,)
    return per_sample.sum()


def smooth_loss(x, valid=None):
    """L_s per sample, summed: Σ_t,a (|ΔP|² + |ΔQ|²)·mask / Σ mask, P = dims 0:144, Q = dims 154:235 (trans + Halpe),
    on normalised values; mask = valid_t ∧ valid_{t+1} (valid (B,T), None = all frames)."""
    B, T, A, _ = x.shape
    dp = x[:, 1:, :, :POSE_DIM] - x[:, :-1, :, :POSE_DIM]
    dq = x[:, 1:, :, TRANS_BEGIN:] - x[:, :-1, :, TRANS_BEGIN:]
    term = (dp ** 2).sum(-1) + (dq ** 2).sum(-1)                                   # (B,T-1,A)
    if valid is None:
        pair = torch.ones(B, T - 1, A, dtype=x.dtype)
    else:
        v = valid.reshape(B, T) > 0.5
        pair = (v[:, 1:] & v[:, :-1]).to(x.dtype)[..., None].expand(B, T - 1, A)
    denom = pair.sum(dim=(1, 2))                                                    # (B,)
    per_sample = torch.where(denom > 0, (term * pair).sum(dim=(1, 2)) / denom.clamp_min(1.0), torch.zeros_like(denom))
    return per_sample.sum()


def prior_log_d(x, model, body_disc: Optional[AMPDiscriminator], interaction_disc: Optional[InteractionAMPDiscriminator],
                valid=None):
    """The paper's discriminator prior (not in the release; our definition, DESIGN.md §5), summed over samples:
    L_p = mean over valid frames and persons of the body log D + mean over valid frames of the interaction log D.
    Both discriminators see de-normalised values: the rotation matrices of SMPL joints 1..21 (from the 6D),
    and for the interaction feature also betas and transl. x (B,T,2,235) normalised; valid (B,T) or None."""
    B, T, A, _ = x.shape
    mean, std = model.global_mean, model.global_std
    real = x * std + mean                                                            # (B,T,A,235) de-normalised
    rot = rotation_6d_to_matrix(real[..., :POSE_DIM].reshape(B, T, A, 24, 6))[..., 1:22, :, :]   # (B,T,A,21,3,3)
    w = torch.ones(B, T, dtype=x.dtype) if valid is None else (valid.reshape(B, T) > 0.5).to(x.dtype)
    frames = w.sum(dim=1).clamp_min(1.0)                                             # (B,)
    total = torch.zeros((), dtype=x.dtype)
    if body_disc is not None:
        body = body_disc.log_d(rot.reshape(-1, 21, 3, 3)).reshape(B, T, A)           # (B,T,A)
        total = total + ((body * w[..., None]).sum(dim=(1, 2)) / (A * frames)).sum()
    if interaction_disc is not None:
        betas = real[..., SHAPE_BEGIN:TRANS_BEGIN]                                   # (B,T,A,10)
        transl = real[..., TRANS_BEGIN:HALPE_BEGIN]                                  # (B,T,A,3)
        n = B * T
        feats = interaction_features(rot[:, :, 0].reshape(n, 21, 3, 3), betas[:, :, 0].reshape(n, -1),
                                     transl[:, :, 0].reshape(n, -1), rot[:, :, 1].reshape(n, 21, 3, 3),
                                     betas[:, :, 1].reshape(n, -1), transl[:, :, 1].reshape(n, -1))   # (B·T,404)
        inter = interaction_disc.log_d(feats).reshape(B, T)
        total = total + ((inter * w).sum(dim=1) / frames).sum()
    return total


@dataclasses.dataclass
class SamplerOptions:
    steps: int = 30
    contact_weight: float = 200.0      # release: v −= 200 · mask ⊙ ∂L_c/∂x_k
    smooth_weight: float = 400.0       # release: v −= 400·k/N · ∂L_s/∂x_k for 0 < k < N−2
    prior_weight: float = 0.0          # paper η: v += η · ∂L_p/∂x_k at every step (0 = off, the release)
    guidance_target: str = "x_k"       # "x_k" (release) or "x1_hat": losses on x̂₁ = x_k + (1 − t_k)·f(x_k),
    #                                    gradients w.r.t. x_k through the velocity network
    release_hand_order: bool = False
    pose_format: str = "axis_angle"
    integration_strength: float = 1.0
    record_steps: bool = True          # keep x_steps, v_steps and the guidance gradients


@dataclasses.dataclass
class SampleResult:
    out: torch.Tensor                  # (B,T,2,235) de-normalised final state
    x_steps: List[torch.Tensor]        # K+1 states (B,T,2,235), normalised
    v_steps: List[torch.Tensor]        # K raw network velocities
    contact_grads: List[Optional[torch.Tensor]]   # K masked ∂L_c/∂x_k (None when off / no active contact)
    smooth_grads: List[Optional[torch.Tensor]]    # K ∂L_s/∂x_k (None when its weight is 0)
    prior_grads: List[Optional[torch.Tensor]]     # K ∂L_p/∂x_k (None when off)


def flow_time(k: int, steps: int) -> torch.Tensor:
    """t_k = float32(k)·float32(1/N), as torch computes ones(B)·k·dt in float32."""
    return torch.tensor(float(k), dtype=torch.float32) * torch.tensor(1.0 / steps, dtype=torch.float32)


def smooth_weight_at(k: int, options: SamplerOptions) -> float:
    """400·k/N for k < N−2, else 0 (computed in double as the release's Python does)."""
    return options.smooth_weight * (k / options.steps) if k < options.steps - 2 else 0.0


def guidance_step(model: VelocityTransformer, x, k: int, cond, obj_tokens, obj_pose, contact_points, contact_valid,
                  keypoints_fn: Optional[KeypointsFn], options: SamplerOptions, valid=None,
                  body_disc=None, interaction_disc=None):
    """One step's network velocity and guidance gradients at state x (B,T,2,235) normalised.
    Returns (v_network, guided v, masked contact grad or None, smooth grad or None, prior grad or None)."""
    B = x.shape[0]
    t = flow_time(k, options.steps).expand(B).contiguous()
    through_network = options.guidance_target == "x1_hat"
    if options.guidance_target not in ("x_k", "x1_hat"):
        raise ValueError(f"guidance_target must be 'x_k' or 'x1_hat', got {options.guidance_target!r}")
    use_contact = (options.contact_weight != 0 and keypoints_fn is not None and bool((contact_valid > 0).any()))
    w_s = smooth_weight_at(k, options)
    use_prior = options.prior_weight != 0 and (body_disc is not None or interaction_disc is not None)
    grad_c = grad_s = grad_p = None
    with torch.enable_grad():
        xg = x.detach().requires_grad_(True)
        if through_network:
            v_graph = model.inference(xg, t, cond, obj_tokens, obj_pose)
            target = xg + (1.0 - t).reshape(B, 1, 1, 1) * v_graph                     # x̂₁
            v = v_graph.detach()
        else:
            with torch.no_grad():
                v = model.inference(x, t, cond, obj_tokens, obj_pose)                # (B,T,2,235)
            target = xg
        v_network = v
        if use_contact:
            lc = contact_loss(target, model, contact_points, contact_valid, keypoints_fn,
                              options.release_hand_order, options.pose_format)
            (g,) = torch.autograd.grad(lc, xg, retain_graph=through_network)
            grad_c = torch.where(contact_gradient_mask().to(x.device), g, torch.zeros_like(g))
            v = v - options.contact_weight * grad_c
        if w_s > 0:
            (grad_s,) = torch.autograd.grad(smooth_loss(target, valid), xg, retain_graph=through_network)
            v = v - w_s * grad_s
        if use_prior:
            (grad_p,) = torch.autograd.grad(prior_log_d(target, model, body_disc, interaction_disc, valid), xg)
            v = v + options.prior_weight * grad_p
    return v_network, v, grad_c, grad_s, grad_p


def guided_sample(model: VelocityTransformer, x0, cond, obj_tokens, obj_pose, contact_points, contact_valid,
                  keypoints_fn: Optional[KeypointsFn], options: SamplerOptions = SamplerOptions(), valid=None,
                  stage_hook: Optional[Callable[[int, torch.Tensor], torch.Tensor]] = None,
                  body_disc: Optional[AMPDiscriminator] = None,
                  interaction_disc: Optional[InteractionAMPDiscriminator] = None) -> SampleResult:
    """The release's sample_with_condition (§1.5) with x0 injected: K Euler steps, guidance gradients w.r.t. the
    current state x_k by torch.autograd.grad (no backprop through the network unless guidance_target is
    "x1_hat"), the stage hook (physics) after the update at k == K−2. x0 (B,T,2,235) normalised."""
    N = options.steps
    dt = 1.0 / N
    x = x0.detach().clone()
    result = SampleResult(out=None, x_steps=[x.clone()] if options.record_steps else [], v_steps=[],
                          contact_grads=[], smooth_grads=[], prior_grads=[])
    for k in range(N):
        v_network, v, grad_c, grad_s, grad_p = guidance_step(model, x, k, cond, obj_tokens, obj_pose, contact_points,
                                                             contact_valid, keypoints_fn, options, valid,
                                                             body_disc, interaction_disc)
        v = v * options.integration_strength
        x = (x + v * dt).detach()
        if stage_hook is not None and k == N - 2:
            x = stage_hook(k, x).detach()
        if options.record_steps:
            result.x_steps.append(x.clone())
            result.v_steps.append(v_network)
            result.contact_grads.append(grad_c)
            result.smooth_grads.append(grad_s)
            result.prior_grads.append(grad_p)
    result.out = x * model.global_std + model.global_mean
    return result


# ---------------------------------------------------------------------------------------------------------
# Self-test against the release's listing
# ---------------------------------------------------------------------------------------------------------
def parse_listing(path) -> Dict[str, Dict[str, tuple]]:
    """RELEASE_STATE_DICT.txt → {section title: {key: shape}}."""
    sections: Dict[str, Dict[str, tuple]] = {}
    current = None
    for line in pathlib.Path(path).read_text().splitlines():
        if line.startswith("===="):
            current = line.strip("= ").strip()
            sections[current] = {}
        elif current and "\t" in line and line.split("\t")[1].startswith("("):
            name, shape = line.split("\t")[:2]
            sections[current][name] = tuple(int(s) for s in shape.strip("()").split(",") if s.strip())
    return sections


def state_dict_shapes(module: nn.Module) -> Dict[str, tuple]:
    return {k: tuple(v.shape) for k, v in module.state_dict().items()}


def compare_keys(ours: Dict[str, tuple], release: Dict[str, tuple]) -> List[str]:
    problems = [f"missing {k} {s}" for k, s in release.items() if k not in ours]
    problems += [f"extra {k} {s}" for k, s in ours.items() if k not in release]
    problems += [f"shape of {k}: ours {ours[k]}, release {release[k]}" for k in release if k in ours and ours[k] != release[k]]
    order_ours = [k for k in ours if k in release]
    order_release = [k for k in release if k in ours]
    if not problems and order_ours != order_release:
        problems.append("same keys, different order")
    return problems


def default_listing_path() -> pathlib.Path:
    return REPO.parent / "shared" / "RELEASE_STATE_DICT.txt"


def self_test(listing_path) -> int:
    sections = parse_listing(listing_path)
    expectations = [
        ("interhuman_flow_BPS_prior (motion model, smpl=None)", VelocityTransformer(FULL_VELOCITY), 273),
        ("contact_point_generator", ContactPointGenerator(FULL_CONTACT), 73),
        ("AMPDiscriminator", AMPDiscriminator(FULL_BODY_DISC), 52),
        ("InteractionAMPDiscriminator(input_dim=404)", InteractionAMPDiscriminator(FULL_INTERACTION_DISC), 6),
    ]
    failures = 0
    for title, module, count in expectations:
        release = sections.get(title)
        if release is None:
            print(f"FAIL {title}: section not found in {listing_path}")
            failures += 1
            continue
        ours = state_dict_shapes(module)
        problems = compare_keys(ours, release)
        if len(release) != count:
            problems.append(f"listing has {len(release)} entries, expected {count}")
        status = "ok  " if not problems else "FAIL"
        print(f"{status} {title}: {len(ours)} ours / {len(release)} release entries")
        for p in problems[:20]:
            print(f"     {p}")
        failures += bool(problems)
    # Reduced models use only key names of the full-size model (fewer blocks/layers, smaller shapes).
    for name, full, reduced in [("velocity", VelocityTransformer(FULL_VELOCITY), VelocityTransformer(REDUCED_VELOCITY)),
                                ("contact", ContactPointGenerator(FULL_CONTACT), ContactPointGenerator(REDUCED_CONTACT)),
                                ("body disc", AMPDiscriminator(FULL_BODY_DISC), AMPDiscriminator(REDUCED_BODY_DISC)),
                                ("interaction disc", InteractionAMPDiscriminator(FULL_INTERACTION_DISC),
                                 InteractionAMPDiscriminator(REDUCED_INTERACTION_DISC))]:
        full_keys = list(full.state_dict().keys())
        same = all(k in full_keys for k in reduced.state_dict().keys())
        print(f"{'ok  ' if same else 'FAIL'} reduced {name}: {len(reduced.state_dict())} keys, all full-size key names")
        failures += not same
    # Parameter counts stated in RELEASE_ARCHITECTURE.md §1.1, §2, §4.
    for name, module, expected in [("velocity", VelocityTransformer(FULL_VELOCITY), 61_003_358),
                                   ("contact", ContactPointGenerator(FULL_CONTACT), 3_676_828),
                                   ("body disc", AMPDiscriminator(FULL_BODY_DISC), 1_741_846),
                                   ("interaction disc", InteractionAMPDiscriminator(FULL_INTERACTION_DISC), 338_945)]:
        got = sum(p.numel() for p in module.parameters())
        print(f"{'ok  ' if got == expected else 'FAIL'} {name}: {got} parameters (release {expected})")
        failures += got != expected
    print("self-test", "passed" if failures == 0 else f"FAILED ({failures})")
    return 1 if failures else 0


def compare_with_release(release_dir, steps: int = 4) -> int:
    """Loads our modules' weights into the release's OWN classes from a checkout of boycehbz/StaCOM (imported at
    run time, never vendored) and compares: conditioning, object tokens, one velocity evaluation, the contact
    regressor, both discriminators, the rotation chain with its gradient, and `steps` steps of the guided sampler
    (release hand order) with a linear stand-in body model. Prints max |diff| per item; fails above 1e-5·max|ref|."""
    import contextlib
    import io
    import os
    import tempfile
    import types

    release_dir = pathlib.Path(release_dir).resolve()
    if not (release_dir / "model" / "interhuman_flow_BPS_prior.py").is_file():
        print(f"{release_dir}: not a StaCOM checkout (model/interhuman_flow_BPS_prior.py missing)", file=sys.stderr)
        return 2
    stats = release_dir / "data"
    if not (stats / "global_mean_235.npy").is_file():
        stats = REPO.parent / "shared" / "data" / "stacom_test01"
    try:
        import tqdm.auto  # noqa: F401  (the release imports it; a stand-in when it is not installed)
    except ImportError:
        stub, stub_auto = types.ModuleType("tqdm"), types.ModuleType("tqdm.auto")
        stub_auto.tqdm = lambda iterable=None, *a, **k: iterable
        stub.auto = stub_auto
        sys.modules.update({"tqdm": stub, "tqdm.auto": stub_auto})
    sys.path.insert(0, str(release_dir))
    work = tempfile.mkdtemp(prefix="stacom_release_compare_")
    os.makedirs(os.path.join(work, "data"))
    for name in ("global_mean_235.npy", "global_std_235.npy"):
        os.symlink(stats / name, os.path.join(work, "data", name))
    cwd = os.getcwd()
    os.chdir(work)   # the release's constructor reads ./data/global_*_235.npy
    try:
        from model.amp_discriminator import AMPDiscriminator as ReleaseBodyDisc
        from model.amp_discriminator import InteractionAMPDiscriminator as ReleaseInteractionDisc
        from model.contact_point_generator import contact_point_generator as ReleaseContact
        from model.interhuman_flow_BPS_prior import InterhumanFlow_BPS_DualDisc as ReleaseVelocity
        from utils import rotation_conversions as release_rot
        release_velocity = ReleaseVelocity(None).eval()
    finally:
        os.chdir(cwd)
    results = []

    def record(name, ours, theirs):
        diff = float((ours.double() - theirs.double()).abs().max())
        scale = float(theirs.abs().max())
        results.append((name, diff, scale, diff <= 1e-5 * max(scale, 1e-30)))

    gen = torch.Generator().manual_seed(5)
    mean, std = release_velocity.global_mean.clone(), release_velocity.global_std.clone()
    ours = VelocityTransformer(FULL_VELOCITY, mean, std).eval()
    with torch.no_grad():
        for p in ours.parameters():
            p.normal_(0.0, 0.05, generator=gen)
    release_velocity.load_state_dict(ours.state_dict(), strict=True)
    B, T = 1, 128
    obj_pose = torch.zeros(B, T, 4, 4)
    obj_pose[..., :3, :3] = rotation_6d_to_matrix(torch.randn(B, T, 6, generator=gen))
    obj_pose[..., :3, 3] = torch.randn(B, T, 3, generator=gen)
    obj_pose[..., 3, 3] = 1.0
    bps = torch.rand(B, 1, 1024, generator=gen).expand(B, T, 1024).contiguous()
    cp = torch.randn(B, T, 2, 2, 3, generator=gen)
    cv = torch.rand(B, T, 2, 2, generator=gen)
    cn = torch.randn(B, T, 2, 2, 3, generator=gen)
    x = torch.randn(B, T, 2, FEATURE_DIM, generator=gen)
    data = {"x": torch.zeros(B, T, 2, FEATURE_DIM), "obj_pose": obj_pose, "obj_bps": bps, "contact_points": cp,
            "contact_valid": cv, "contact_normals": cn, "data_shape": [B, T, 2], "pose": torch.zeros(B, T, 2, 72),
            "valid": torch.ones(B, T)}
    with torch.no_grad():
        c_rel, o_rel = release_velocity.condition_process(data)
        c_our, o_our = ours.condition_process(obj_pose, bps[:, 0], cp, cv, cn)
        record("cond", c_our, c_rel)
        record("object tokens", o_our, o_rel)
        t = flow_time(12, 30)
        v_rel = release_velocity.inference(x, t.reshape(1, 1, 1, 1), c_rel, o_rel, data, torch.zeros_like(x))
        record("velocity (full size)", ours.inference(x, t.reshape(1), c_our, o_our, obj_pose), v_rel)
    contact = ContactPointGenerator(FULL_CONTACT).eval()
    with torch.no_grad():
        for p in contact.parameters():
            p.normal_(0.0, 0.05, generator=gen)
    release_contact = ReleaseContact().eval()
    release_contact.load_state_dict(contact.state_dict(), strict=True)
    points_in = torch.randn(B, T, 64, 7, generator=gen)
    with torch.no_grad():
        out_rel = release_contact({"obj_bps": bps, "obj_pose": obj_pose, "obj_points": points_in})
        pts, logits = contact(bps, obj_pose, points_in)
    record("contact points", pts, out_rel["pred_contact_points"])
    record("contact logits", logits, out_rel["pred_contact_logits"])
    body, inter = AMPDiscriminator().eval(), InteractionAMPDiscriminator().eval()
    release_body, release_inter = ReleaseBodyDisc().eval(), ReleaseInteractionDisc(404).eval()
    release_body.load_state_dict(body.state_dict(), strict=True)
    release_inter.load_state_dict(inter.state_dict(), strict=True)
    rot = torch.randn(7, 21, 3, 3, generator=gen)
    feats = torch.randn(5, 404, generator=gen)
    with torch.no_grad():
        record("body discriminator", body(rot), release_body(rot))
        record("interaction discriminator", inter(feats), release_inter(feats))
    d6 = torch.randn(1000, 6, generator=gen, dtype=torch.float64)
    weights = torch.randn(1000, 3, generator=gen, dtype=torch.float64)
    a, b = d6.clone().requires_grad_(True), d6.clone().requires_grad_(True)
    aa_rel = release_rot.matrix_to_axis_angle(release_rot.rotation_6d_to_matrix(a))
    aa_our = matrix_to_axis_angle(rotation_6d_to_matrix(b))
    record("6D -> axis-angle", aa_our, aa_rel)
    (g_rel,) = torch.autograd.grad((aa_rel * weights).sum(), a)
    (g_our,) = torch.autograd.grad((aa_our * weights).sum(), b)
    record("6D -> axis-angle gradient", g_our, g_rel)
    # Sampler: a linear stand-in for SMPL-X (Halpe keypoints = W·[sin(pose), betas, transl] + transl).
    lin = torch.randn(26, 66 + 10 + 3, generator=gen) * 0.1

    class StandInBody(torch.nn.Module):
        def forward(self, betas, pose, transl, halpe=True):
            feat = torch.cat([torch.sin(pose[:, :66]), betas, transl], dim=1)        # joints 22/23 unused
            keypoints = (feat @ lin.T)[:, :, None] + transl[:, None, :]
            return keypoints, keypoints

    def keypoints_fn(pose, betas, transl):
        return StandInBody()(betas, pose.reshape(pose.shape[0], -1), transl)[1]

    x0 = torch.randn(B, T, 2, FEATURE_DIM, generator=gen)
    release_velocity.smpl = StandInBody()
    release_velocity.use_cmaes_physics = False
    release_velocity.sampling_num_steps = steps
    release_velocity.generate_noise = lambda init_pose, noise=None: (x0.clone(), torch.zeros_like(init_pose))
    with torch.no_grad(), contextlib.redirect_stdout(io.StringIO()):
        out_rel = release_velocity.sample_with_condition(data, c_rel, o_rel, None)
    res = guided_sample(ours, x0, c_our, o_our, obj_pose, cp, cv, keypoints_fn,
                        SamplerOptions(steps=steps, release_hand_order=True), valid=torch.ones(B, T))
    record(f"guided sampler, {steps} steps", res.out, out_rel)
    failures = 0
    for name, diff, scale, ok in results:
        print(f"{'ok  ' if ok else 'FAIL'} {name}: max |diff| {diff:.3g} (max |release| {scale:.3g})")
        failures += not ok
    print("comparison with the release", "passed" if failures == 0 else f"FAILED ({failures})")
    return 1 if failures else 0


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--self-test", action="store_true", help="check keys/shapes against the release listing")
    parser.add_argument("--listing", default=str(default_listing_path()), help="path of RELEASE_STATE_DICT.txt")
    parser.add_argument("--compare-release", metavar="DIR",
                        help="a checkout of boycehbz/StaCOM: compare against the release's own classes")
    parser.add_argument("--steps", type=int, default=4, help="sampler steps for --compare-release")
    args = parser.parse_args(argv)
    if args.compare_release:
        return compare_with_release(args.compare_release, args.steps)
    if args.self_test:
        if not pathlib.Path(args.listing).is_file():
            print(f"release listing not found: {args.listing} (pass --listing)", file=sys.stderr)
            return 2
        return self_test(args.listing)
    parser.print_help()
    return 0


if __name__ == "__main__":
    sys.exit(main())
