#!/usr/bin/python3
"""tools/reference/release_contact.py — the release's contact-point regressor (release class
contact_point_generator, docs/RELEASE_NETWORKS.md §2) and the per-frame point input the demo builds for it (§3).

Part of the PyTorch reference of the release (release_models.py imports every module).
"""
import dataclasses

import torch
import torch.nn as nn

from release_layers import NUM_HANDS, NUM_PERSONS, OBJECT_POSE_DIM, object_pose_feature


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


FULL_CONTACT = ContactConfig()
REDUCED_CONTACT = ContactConfig(hidden_dim=32, num_heads=4, num_layers=2, ff_size=64, point_feat_dim=16)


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
