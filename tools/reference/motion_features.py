#!/usr/bin/python3
"""tools/reference/motion_features.py — the PyTorch reference of the motion feature extractor that `stacom eval`
uses for FID (engine/metrics/motion_features.h; trained by tools/train/train_features.py):

  canonical frame: origin = the mid-point of the two pelvises at the first frame on the floor (y kept), turned about
  +y so that person 0 → person 1 at the first frame points along +x;
  per frame (138): both persons' 22 joints in that frame (2·66), then both pelvises' velocities (2·3, m/s at 30 fps,
  zero at the first frame);
  network: (x − input_mean) / input_std → Linear(138,128) GELU → Conv1d(128,128,k5,s2) GELU → Conv1d(128,128,k5,s2)
  GELU → mean over time → Linear(128,64) [= the feature] → GELU → Linear(64,4) (the motion-type classifier).
"""
import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F

MOTION_TYPES = ["lift", "carry-straight", "carry-turn", "rotate"]
FRAME_DIM = 138
FEATURE_DIM = 64
JOINTS = 22


def frame_features(joints: np.ndarray) -> np.ndarray:
    """joints (T, 2, J≥22, 3) world → (T, 138) in the canonical frame (float64 arithmetic, float32 out)."""
    return frame_features_float64(joints).astype(np.float32)


def frame_features_float64(joints: np.ndarray) -> np.ndarray:
    """frame_features in float64 throughout."""
    j = joints[:, :, :JOINTS].astype(np.float64)
    p0, p1 = j[0, 0, 0], j[0, 1, 0]
    origin = np.array([(p0[0] + p1[0]) / 2, 0.0, (p0[2] + p1[2]) / 2])
    d = p1 - p0
    yaw = np.arctan2(d[2], d[0])  # turn by −yaw about y: x' = c·x + s·z, z' = −s·x + c·z with the angle of d
    c, s = np.cos(yaw), np.sin(yaw)
    rel = j - origin
    x = c * rel[..., 0] + s * rel[..., 2]
    z = -s * rel[..., 0] + c * rel[..., 2]
    canon = np.stack([x, rel[..., 1], z], axis=-1)          # (T,2,22,3)
    vel = np.zeros((j.shape[0], 2, 3))
    vel[1:] = (canon[1:, :, 0] - canon[:-1, :, 0]) * 30.0
    return np.concatenate([canon.reshape(j.shape[0], -1), vel.reshape(j.shape[0], -1)], axis=1)


class MotionFeatures(nn.Module):
    def __init__(self):
        super().__init__()
        self.register_buffer("input_mean", torch.zeros(FRAME_DIM))   # per-dim statistics of the training windows
        self.register_buffer("input_std", torch.ones(FRAME_DIM))
        self.frame = nn.Linear(FRAME_DIM, 128)
        self.conv1 = nn.Conv1d(128, 128, 5, stride=2)
        self.conv2 = nn.Conv1d(128, 128, 5, stride=2)
        self.feature = nn.Linear(128, FEATURE_DIM)
        self.classify = nn.Linear(FEATURE_DIM, len(MOTION_TYPES))

    def features(self, x):  # x (B, T, 138) → (B, 64)
        h = F.gelu(self.frame((x - self.input_mean) / self.input_std)).transpose(1, 2)
        h = F.gelu(self.conv2(F.gelu(self.conv1(h))))
        return self.feature(h.mean(dim=2))

    def forward(self, x):
        return self.classify(F.gelu(self.features(x)))


