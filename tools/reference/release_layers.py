#!/usr/bin/python3
"""tools/reference/release_layers.py — what the reference modules of the release's networks share: the 235-d
per-person feature layout (docs/RELEASE_NETWORKS.md §1.2, mirrored by engine/features/motion_layout.h), the
rotation conversions with pytorch3d's conventions (§5) and the object-pose feature (§1.3).

Part of the PyTorch reference of the release (release_models.py imports every module).
"""
import pathlib

import torch
import torch.nn.functional as F

HERE = pathlib.Path(__file__).resolve().parent
REPO = HERE.parent.parent

# ---------------------------------------------------------------------------------------------------------
# The 235-d per-person feature vector (docs/RELEASE_NETWORKS.md §1.2)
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

# Halpe-26 wrist indices (docs/RELEASE_NETWORKS.md §6): 9 = LWrist, 10 = RWrist.
HALPE_LEFT_WRIST = 9
HALPE_RIGHT_WRIST = 10


# ---------------------------------------------------------------------------------------------------------
# Rotations (pytorch3d conventions, docs/RELEASE_NETWORKS.md §5; docs/ARCHITECTURE.md §3: 6D = first two ROWS)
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
