#!/usr/bin/python3
"""tools/reference/release_discriminators.py — the release's two motion discriminators (model/amp_discriminator.py,
docs/RELEASE_NETWORKS.md §4): AMPDiscriminator (per-joint body pose) and InteractionAMPDiscriminator (the
two-person pair feature).

Part of the PyTorch reference of the release (release_models.py imports every module).
"""
import dataclasses

import torch
import torch.nn as nn
import torch.nn.functional as F

# Body-discriminator joint weights (§4): 16 ones, 1.5 at 16..19, 2.0 at 20, 1.0 at 21 (the release sets
# 20 and 21 to 2.0 and then overwrites the last entry with 1.0); they sum to 25.
BODY_DISC_JOINT_WEIGHTS = [1.0] * 16 + [1.5] * 4 + [2.0, 1.0]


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


FULL_BODY_DISC = BodyDiscConfig()
REDUCED_BODY_DISC = BodyDiscConfig(channels=8, hidden_dim=64)
FULL_INTERACTION_DISC = InteractionDiscConfig()
REDUCED_INTERACTION_DISC = InteractionDiscConfig(hidden1=64, hidden2=32)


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
