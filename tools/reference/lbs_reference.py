"""tools/reference/lbs_reference.py — a PyTorch reference of the SMPL-X body forward and of the release's
rotation conversions, written with torch ops from the published algorithm, for parity fixtures.

Sources of facts (no code copied):
  - SMPL (Loper et al. 2015) / SMPL-X (Pavlakos et al. 2019): shape blend, joint regression, pose correctives
    from (R_j − I) of the non-root joints, forward kinematics, linear blend skinning;
  - vchoutas/smplx lbs.py / body_models.py: posedirs reshaped to (P, V·3), the relative-joint transform chain,
    A_j = G_j with its translation reduced by G_j·J_j, batch_rodrigues' angle = ‖v + 1e-8‖, translation
    added to joints and vertices, hands_mean added (flat_hand_mean=False);
  - the StaCOM release's rotation conversions (docs/RELEASE_NETWORKS.md §5): 6D = first two rows with
    F.normalize Gram–Schmidt; matrix → quaternion of old PyTorch3D (argmax candidate, floor 0.1, no sign
    standardisation); quaternion → axis-angle with the small-angle series below 1e-6.

Everything takes float32 tensors and is differentiable with torch.autograd.
"""
import numpy as np
import torch
import torch.nn.functional as F


# --------------------------------------------------------------------------------------------
# Rotations

def rotation_6d_to_matrix(d6):
    """(..., 6) → (..., 3, 3): rows b1, b2, b3 by Gram–Schmidt (F.normalize, eps 1e-12)."""
    a1, a2 = d6[..., :3], d6[..., 3:]
    b1 = F.normalize(a1, dim=-1)
    b2 = F.normalize(a2 - (b1 * a2).sum(-1, keepdim=True) * b1, dim=-1)
    b3 = torch.cross(b1, b2, dim=-1)
    return torch.stack((b1, b2, b3), dim=-2)


def batch_rodrigues(aa):
    """(N, 3) → (N, 3, 3), Rodrigues with the angle taken as ‖aa + 1e-8‖ (smplx)."""
    angle = torch.norm(aa + 1e-8, dim=1, keepdim=True)
    n = aa / angle
    c = torch.cos(angle)[:, :, None]
    s = torch.sin(angle)[:, :, None]
    x, y, z = n[:, 0], n[:, 1], n[:, 2]
    zero = torch.zeros_like(x)
    K = torch.stack([zero, -z, y, z, zero, -x, -y, x, zero], dim=1).view(-1, 3, 3)
    eye = torch.eye(3, dtype=aa.dtype)[None]
    return eye + s * K + (1 - c) * torch.bmm(K, K)


def _sqrt_positive_part(x):
    out = torch.zeros_like(x)
    pos = x > 0
    out[pos] = torch.sqrt(x[pos])
    return out


def matrix_to_quaternion_old(m):
    """(..., 3, 3) → (..., 4) (w, x, y, z): the candidate with the largest |q_i|, divided by 2·max(|q_i|, 0.1)."""
    batch = m.shape[:-2]
    m00, m01, m02, m10, m11, m12, m20, m21, m22 = torch.unbind(m.reshape(batch + (9,)), dim=-1)
    q_abs = _sqrt_positive_part(torch.stack([1.0 + m00 + m11 + m22, 1.0 + m00 - m11 - m22,
                                             1.0 - m00 + m11 - m22, 1.0 - m00 - m11 + m22], dim=-1))
    cand = torch.stack([
        torch.stack([q_abs[..., 0] ** 2, m21 - m12, m02 - m20, m10 - m01], dim=-1),
        torch.stack([m21 - m12, q_abs[..., 1] ** 2, m10 + m01, m02 + m20], dim=-1),
        torch.stack([m02 - m20, m10 + m01, q_abs[..., 2] ** 2, m12 + m21], dim=-1),
        torch.stack([m10 - m01, m20 + m02, m21 + m12, q_abs[..., 3] ** 2], dim=-1),
    ], dim=-2)
    floor = torch.tensor(0.1, dtype=q_abs.dtype)
    cand = cand / (2.0 * q_abs[..., None].max(floor))
    choice = F.one_hot(q_abs.argmax(dim=-1), num_classes=4) > 0.5
    return cand[choice, :].reshape(batch + (4,))


def quaternion_to_axis_angle(q):
    """(..., 4) → (..., 3)."""
    norms = torch.norm(q[..., 1:], p=2, dim=-1, keepdim=True)
    half = torch.atan2(norms, q[..., :1])
    angles = 2 * half
    small = angles.abs() < 1e-6
    ratio = torch.empty_like(angles)
    ratio[~small] = torch.sin(half[~small]) / angles[~small]
    ratio[small] = 0.5 - (angles[small] * angles[small]) / 48
    return q[..., 1:] / ratio


def matrix_to_axis_angle(m):
    return quaternion_to_axis_angle(matrix_to_quaternion_old(m))


# --------------------------------------------------------------------------------------------
# Body model

class TorchBody:
    """SMPL-X arrays as float32 tensors (cast exactly as the C++ loader casts them)."""

    def __init__(self, arrays, num_betas=10):
        f32 = lambda k: torch.from_numpy(np.asarray(arrays[k], dtype=np.float32))
        self.v_template = f32("v_template")                       # (V, 3)
        V = self.v_template.shape[0]
        sd = f32("shapedirs")                                     # (V, 3, S)
        S = sd.shape[2]
        shape_coeffs = 300 if S >= 300 else min(S, 10)
        self.num_betas = min(num_betas, shape_coeffs)
        self.shapedirs = sd[:, :, :self.num_betas]                # (V, 3, B)
        self.J_regressor = f32("J_regressor")                     # (J, V)
        J = self.J_regressor.shape[0]
        self.parents = [-1] + [int(p) for p in np.asarray(arrays["kintree_table"])[0, 1:]]
        self.weights = f32("weights")                             # (V, J)
        P = 9 * (J - 1)
        self.posedirs = f32("posedirs").reshape(V * 3, P).t()     # (P, V·3), smplx's layout
        self.num_joints = J
        # Default rotations of joints the caller does not give: zero axis-angle (jaw, eyes) → batch_rodrigues,
        # hands from hands_mean (flat_hand_mean=False, zero PCA coefficients).
        full_aa = torch.zeros(J, 3)
        if "hands_meanl" in arrays and J == 55:
            full_aa[25:40] = f32("hands_meanl").reshape(15, 3)
            full_aa[40:55] = f32("hands_meanr").reshape(15, 3)
        self.default_rotations = batch_rodrigues(full_aa)          # (J, 3, 3)

    def forward(self, rotations, betas, transl):
        """rotations (N, Jr, 3, 3) of joints 0..Jr−1, betas (N, nb), transl (N, 3) → joints (N, J, 3), verts (N, V, 3)."""
        N, Jr = rotations.shape[:2]
        J = self.num_joints
        R = torch.cat([rotations, self.default_rotations[Jr:][None].expand(N, -1, -1, -1)], dim=1)  # (N, J, 3, 3)
        nb = betas.shape[1]
        v_shaped = self.v_template[None] + torch.einsum("nb,vkb->nvk", betas, self.shapedirs[:, :, :nb])
        Jrest = torch.einsum("jv,nvk->njk", self.J_regressor, v_shaped)                 # (N, J, 3)
        pose_feature = (R[:, 1:] - torch.eye(3)[None, None]).reshape(N, -1)            # (N, P)
        v_posed = v_shaped + (pose_feature @ self.posedirs).reshape(N, -1, 3)          # (N, V, 3)
        parent_pos = torch.cat([torch.zeros(N, 1, 3), Jrest[:, self.parents[1:]]], dim=1)
        rel = Jrest - parent_pos                                                        # (N, J, 3)
        top = torch.cat([R, rel[..., None]], dim=-1)                                    # (N, J, 3, 4)
        bottom = torch.tensor([0.0, 0.0, 0.0, 1.0]).expand(N, J, 1, 4)
        local = torch.cat([top, bottom], dim=-2)                                        # (N, J, 4, 4)
        chain = [local[:, 0]]
        for j in range(1, J):
            chain.append(torch.matmul(chain[self.parents[j]], local[:, j]))
        G = torch.stack(chain, dim=1)                                                   # (N, J, 4, 4)
        posed_joints = G[:, :, :3, 3]
        GJ = torch.matmul(G[:, :, :3, :3], Jrest[..., None])[..., 0]                    # (N, J, 3)
        A = torch.cat([G[:, :, :3, :3], (G[:, :, :3, 3] - GJ)[..., None]], dim=-1)     # (N, J, 3, 4)
        T = torch.einsum("vj,njab->nvab", self.weights, A)                              # (N, V, 3, 4)
        verts = torch.matmul(T[..., :3], v_posed[..., None])[..., 0] + T[..., 3]
        return posed_joints + transl[:, None], verts + transl[:, None]
