#!/usr/bin/python3
"""tools/reference/release_sampler.py — the release's guided Euler sampler (§1.5): the contact, smoothness and
(paper) prior guidance losses, one guidance step, and the whole run with injectable x0 and a pluggable
body-keypoint function for the contact loss.

Part of the PyTorch reference of the release (release_models.py imports every module).
"""
import dataclasses
from typing import Callable, List, Optional

import torch

from release_discriminators import AMPDiscriminator, InteractionAMPDiscriminator, interaction_features
from release_layers import (FEATURE_DIM, HALPE_BEGIN, HALPE_LEFT_WRIST, HALPE_RIGHT_WRIST, NUM_HANDS, POSE_DIM,
                            SHAPE_BEGIN, SHAPE_DIM, TRANS_BEGIN, matrix_to_axis_angle, rotation_6d_to_matrix)
from release_velocity import VelocityTransformer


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
    """Halpe index of hand slot 0 and 1. Storage is [left, right] (docs/ARCHITECTURE.md §3): by default slot 0 is the left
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
    """L_c summed over samples of the per-sample release loss (so each sample's gradient is its own, docs/ARCHITECTURE.md §3).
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
    """The paper's discriminator prior (not in the release; our definition, docs/ARCHITECTURE.md §5), summed over samples:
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
