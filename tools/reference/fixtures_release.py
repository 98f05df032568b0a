#!/usr/bin/python3
"""tools/reference/fixtures_release.py — PyTorch parity fixtures for the release's networks and sampler.

generate(fixtures_root) writes tests/fixtures/release/*.npz (make_fixtures.py calls it). All network
weights come from the deterministic test-weight generator (make_random_weights.test_weight, docs/ARCHITECTURE.md §4),
so the C++ tests regenerate them from (seed, config); only inputs and outputs are committed. Every case
file holds `config_json` (uint8 UTF-8 JSON: architecture, config, seed, notes, the tolerance the test
states). Arrays are float32 with a leading batch dimension B = 1.

  window_inputs.npz     shared inputs of one 128-frame window (synthetic, seeded): obj_pose (1,128,4,4),
                        obj_bps (1,1024), contact_points (1,128,2,2,3), contact_valid (1,128,2,2) (soft, some 0),
                        contact_normals (1,128,2,2,3), global_mean/global_std (235,) (synthetic statistics, with
                        the release's eight 1e-6 std entries), x (1,128,2,235) normalised state, t (1,),
                        surface_points/surface_normals (1024,3) object frame, affordance (1024,)
  velocity_reduced.npz  REDUCED velocity net (seed 1) on the window: cond, obj_tokens, time_embedding (1,d),
                        rel (1,128,2,3) object-in-root-frame feature, tokens_head16 / block0_head16 (1,16,2,d) the
                        motion tokens after the positional encoding and after block 0 (first 16 frames, both
                        persons), velocity (1,128,2,235), and
                        dx_half_sq = ∂(½Σ velocity²)/∂x (backward through the whole network)
  velocity_full.npz     FULL-size velocity net (seed 1) on the window: velocity, time_embedding, and the first
                        16 frames of cond / obj_tokens (cond_head16, obj_tokens_head16)
  contact_reduced.npz / contact_full.npz   contact regressor (seed 2) on the window: obj_points (built as the
                        demo does, not stored: rebuild from surface_points/normals/affordance + obj_pose),
                        points (1,128,2,2,3), logits (1,128,2,2), valid = sigmoid(logits)
  discriminators.npz    full-size body (seed 3) and interaction (seed 4) discriminators: body_rotmats (8,21,3,3),
                        body_logits (8,22), body_score (8), body_log_d (8), body_grad = ∂Σlog D/∂rotmats;
                        inter_features (8,404), inter_logit (8,1), inter_log_d (8), inter_grad (8,404)
  rotations.npz         6D → matrix → quaternion → axis-angle chain of the contact loss (old pytorch3d rules):
                        d6 (64,6), rotmats, quaternions, axis_angle, r (64,3), grad_d6 = ∂Σ r·aa/∂d6
  sampler_inputs.npz    a 32-frame window (same keys as window_inputs without x, t) and x0 (1,32,2,235), the
                        injected normalised noise of the sampler cases
  sampler_smooth_reduced.npz  30-step guided run of the REDUCED net (seed 1) with smoothness guidance only
                        (contact weight 0): out (de-normalised), x_step1, v_step0 (network velocity at x0, t 0),
                        smooth_grad_step1 (∂L_s/∂x_1)
  guidance_step_reduced.npz  paper-mode guidance terms at x0, k = 10: prior_log_d (1,) and prior_grad (REDUCED
                        discriminators, seeds 3/4, release_models.prior_log_d), smooth_loss_x1hat (1,),
                        smooth_grad_x1hat (gradient through the REDUCED velocity net of the smoothness loss on
                        x̂₁ = x + (1 − t)·f(x)) and v_guided_x1hat
  sampler_reduced.npz   the same with contact guidance (200, default hand order: slot 0 = left wrist) on, on the
                        project's synthetic body: out, x_step1, v_step0, contact_grad_step0 (masked),
                        contact_grad_step0_release_order (slot 0 = Halpe 10, --release-hand-order), body_fingerprint. Regenerated only when the C++-written synthetic body is given:
                          STACOM_WRITE_SYNTHETIC_BODY=DIR build/tests/test_body -tc="synthetic body: written*"
                          STACOM_SYNTHETIC_BODY_DIR=DIR /usr/bin/python3 tools/reference/make_fixtures.py --only release

Run: /usr/bin/python3 tools/reference/make_fixtures.py --only release   (or this file directly)
"""
import dataclasses
import json
import os
import pathlib
import sys

import numpy as np
import torch
import torch.nn.functional as F

HERE = pathlib.Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

import convert_checkpoint as cc  # noqa: E402
import make_random_weights as mrw  # noqa: E402
import release_models as rm  # noqa: E402

VELOCITY_SEED = 1
CONTACT_SEED = 2
BODY_DISC_SEED = 3
INTERACTION_DISC_SEED = 4
WINDOW_FRAMES = 128
SAMPLER_FRAMES = 32


def _f32(t):
    return np.ascontiguousarray((t.detach().cpu().numpy() if isinstance(t, torch.Tensor) else np.asarray(t)).astype(np.float32))


def _save(out_dir: pathlib.Path, name: str, config: dict, **arrays):
    path = out_dir / f"{name}.npz"
    entries = {k: _f32(v) for k, v in arrays.items()}
    entries["config_json"] = np.frombuffer(json.dumps(config, sort_keys=True).encode("utf-8"), dtype=np.uint8)
    np.savez_compressed(path, **entries)
    print(f"  wrote {path.name} ({path.stat().st_size // 1024} KiB)")


def _case_config(kind, cfg, seed, **extra):
    config = {"architecture": cc.ARCHITECTURES[kind], "config": cc.model_config(kind, cfg), "seed": seed,
              "weights": "make_random_weights.test_weight(seed, state_dict key, shape); buffers by the architecture"}
    config.update(extra)
    return config


# ---------------------------------------------------------------------------------------------------------
# Synthetic inputs
# ---------------------------------------------------------------------------------------------------------
def synthetic_statistics(gen: torch.Generator):
    """Plausible 235-d statistics: 6D means near the identity rows, the release's eight 1e-6 std entries."""
    mean = torch.zeros(rm.FEATURE_DIM)
    std = torch.ones(rm.FEATURE_DIM)
    for j in range(24):
        mean[6 * j:6 * j + 6] = torch.tensor([1.0, 0.0, 0.0, 0.0, 1.0, 0.0]) + 0.1 * torch.randn(6, generator=gen)
        std[6 * j:6 * j + 6] = 0.2 + 0.2 * torch.rand(6, generator=gen)
    std[rm.SHAPE_BEGIN:rm.TRANS_BEGIN] = 0.5 + torch.rand(10, generator=gen)
    mean[rm.TRANS_BEGIN:rm.HALPE_BEGIN] = torch.tensor([0.2, 0.9, -0.3])
    std[rm.TRANS_BEGIN:rm.HALPE_BEGIN] = torch.tensor([0.8, 0.1, 0.7])
    mean[rm.HALPE_BEGIN:] = (torch.tensor([0.2, 0.9, -0.3]).repeat(26) + 0.2 * torch.randn(78, generator=gen))
    std[rm.HALPE_BEGIN:] = 0.3 + 0.5 * torch.rand(78, generator=gen)
    std[[133, 134, 135, 137, 139, 140, 141, 143]] = 1e-6   # unused parts of joints 22/23, as in the release
    return mean, std


def synthetic_trajectory(T: int) -> torch.Tensor:
    """(1,T,4,4) world-from-object: a yaw sweep with a small tilt, carried forward and lifted."""
    k = torch.arange(T, dtype=torch.float64)
    yaw = 0.8 * torch.sin(k / 40.0)
    tilt = 0.1 * torch.sin(k / 17.0)
    cy, sy, ct, st = torch.cos(yaw), torch.sin(yaw), torch.cos(tilt), torch.sin(tilt)
    ry = torch.zeros(T, 3, 3, dtype=torch.float64)
    ry[:, 0, 0], ry[:, 0, 2], ry[:, 1, 1], ry[:, 2, 0], ry[:, 2, 2] = cy, sy, 1.0, -sy, cy
    rx = torch.zeros(T, 3, 3, dtype=torch.float64)
    rx[:, 0, 0], rx[:, 1, 1], rx[:, 1, 2], rx[:, 2, 1], rx[:, 2, 2] = 1.0, ct, -st, st, ct
    pose = torch.zeros(T, 4, 4, dtype=torch.float64)
    pose[:, :3, :3] = ry @ rx
    pose[:, :3, 3] = torch.stack([0.5 * torch.sin(k / 30.0), 0.8 + 0.2 * k / T, 0.02 * k], dim=1)
    pose[:, 3, 3] = 1.0
    return pose.float()[None]


def synthetic_window(T: int, seed: int) -> dict:
    gen = torch.Generator().manual_seed(seed)
    mean, std = synthetic_statistics(gen)
    obj_pose = synthetic_trajectory(T)
    centre = obj_pose[0, :, :3, 3]                                                         # (T,3)
    offsets = torch.tensor([[[-0.3, 0.0, 0.25], [0.3, 0.0, 0.25]], [[0.3, 0.0, -0.25], [-0.3, 0.0, -0.25]]])
    contact_points = (centre[:, None, None, :] + offsets[None] + 0.02 * torch.randn(T, 2, 2, 3, generator=gen))[None]
    contact_valid = torch.sigmoid(3.0 * torch.randn(1, T, 2, 2, generator=gen))
    contact_valid[0, :10, 1] = 0.0      # person 1 inactive in the first frames: exercises the active-instance mask
    contact_valid[0, 20:24, 0, 0] = 0.0
    contact_normals = F.normalize(torch.randn(1, T, 2, 2, 3, generator=gen), dim=-1)
    obj_bps = 0.05 + 1.15 * torch.rand(1, 1024, generator=gen)
    x = torch.randn(1, T, 2, rm.FEATURE_DIM, generator=gen)
    surface_points = torch.rand(1024, 3, generator=gen) * torch.tensor([0.5, 0.6, 0.8]) - torch.tensor([0.25, 0.3, 0.4])
    surface_normals = F.normalize(torch.randn(1024, 3, generator=gen), dim=-1)
    affordance = -0.2 + 1.4 * torch.rand(1024, generator=gen)                              # outside [0,1] too: clamp
    return {"obj_pose": obj_pose, "obj_bps": obj_bps, "contact_points": contact_points,
            "contact_valid": contact_valid, "contact_normals": contact_normals, "global_mean": mean,
            "global_std": std, "x": x, "t": rm.flow_time(12, 30).reshape(1), "surface_points": surface_points,
            "surface_normals": surface_normals, "affordance": affordance}


# ---------------------------------------------------------------------------------------------------------
# Cases
# ---------------------------------------------------------------------------------------------------------
def velocity_case(out_dir, window, size: str):
    cfg = mrw.SIZES["velocity"][size]
    model = mrw.build_test_model("velocity", size, VELOCITY_SEED, window["global_mean"].numpy(), window["global_std"].numpy())
    x = window["x"].clone().requires_grad_(size == "reduced")
    with torch.set_grad_enabled(size == "reduced"):
        cond, obj_tokens = model.condition_process(window["obj_pose"], window["obj_bps"], window["contact_points"],
                                                   window["contact_valid"], window["contact_normals"])
        temb = model.time_embedding(window["t"])
        rel = torch.stack([model.object_in_root_frame(x[:, :, p], window["obj_pose"]) for p in range(2)], dim=2)
        # Intermediates for localising a mismatch: the motion tokens after the positional encoding and the output
        # of block 0, both persons (each module runs once per person, person 0 first).
        seen = {"tokens": [], "block0": []}
        hooks = [model.sequence_pos_encoder.register_forward_hook(lambda m, i, o: seen["tokens"].append(o)),
                 model.blocks[0].register_forward_hook(lambda m, i, o: seen["block0"].append(o))]
        velocity = model.inference(x, window["t"], cond, obj_tokens, window["obj_pose"])
        for h in hooks:
            h.remove()
        tokens_head16 = torch.stack(seen["tokens"], dim=2)[:, :16]                         # (1,16,2,d)
        block0_head16 = torch.stack(seen["block0"], dim=2)[:, :16]                         # (1,16,2,d)
    config = _case_config("velocity", cfg, VELOCITY_SEED, inputs="window_inputs.npz (x, t, obj_pose, obj_bps, contact_*, "
                          "global_mean/global_std as the model's buffers)",
                          tolerance="max|diff| <= 1e-4 * max|ref|")
    if size == "reduced":
        (dx,) = torch.autograd.grad(0.5 * (velocity ** 2).sum(), x)
        _save(out_dir, "velocity_reduced", config, cond=cond, obj_tokens=obj_tokens, time_embedding=temb, rel=rel,
              tokens_head16=tokens_head16, block0_head16=block0_head16, velocity=velocity, dx_half_sq=dx)
    else:
        _save(out_dir, "velocity_full", config, cond_head16=cond[:, :16], obj_tokens_head16=obj_tokens[:, :16],
              time_embedding=temb, rel=rel, velocity=velocity)


def contact_case(out_dir, window, size: str):
    cfg = mrw.SIZES["contact"][size]
    model = mrw.build_test_model("contact", size, CONTACT_SEED)
    obj_points = rm.build_obj_points(window["obj_pose"], window["surface_points"], window["surface_normals"],
                                     window["affordance"])                                   # (1,T,N,7)
    with torch.no_grad():   # the release runs the contact model under no_grad (torch's fused encoder path)
        points, logits = model(window["obj_bps"], window["obj_pose"], obj_points)
    with torch.enable_grad():  # the unfused path must agree; a self-check of the fixture, not stored
        points_slow, logits_slow = model(window["obj_bps"], window["obj_pose"], obj_points.clone().requires_grad_(True))
    scale = max(float(points.abs().max()), float(logits.abs().max()))
    diff = max(float((points - points_slow).abs().max()), float((logits - logits_slow).abs().max()))
    if diff > 1e-5 * scale:
        raise RuntimeError(f"contact {size}: fused and unfused encoder paths differ by {diff}")
    config = _case_config("contact", cfg, CONTACT_SEED,
                          inputs="window_inputs.npz: obj_bps, obj_pose; obj_points = [M·[p;1], local normal, score] "
                                 "from surface_points, surface_normals, affordance (release_models.build_obj_points)",
                          tolerance="max|diff| <= 1e-4 * max|ref|")
    _save(out_dir, f"contact_{size}", config, points=points, logits=logits, valid=torch.sigmoid(logits))


def discriminator_case(out_dir):
    gen = torch.Generator().manual_seed(11)
    body = mrw.build_test_model("body-disc", "full", BODY_DISC_SEED)
    inter = mrw.build_test_model("interaction-disc", "full", INTERACTION_DISC_SEED)
    rot = rm.rotation_6d_to_matrix(torch.randn(8, 21, 6, generator=gen)).requires_grad_(True)   # (8,21,3,3)
    logits = body(rot)
    score = body.score(rot)
    log_d = body.log_d(rot)
    (body_grad,) = torch.autograd.grad(log_d.sum(), rot)
    rot_b = rm.rotation_6d_to_matrix(torch.randn(8, 21, 6, generator=gen))
    feats = rm.interaction_features(rot.detach(), torch.randn(8, 10, generator=gen), torch.randn(8, 3, generator=gen),
                                    rot_b, torch.randn(8, 10, generator=gen), torch.randn(8, 3, generator=gen))
    feats = feats.requires_grad_(True)
    inter_logit = inter(feats)
    inter_log_d = inter.log_d(feats)
    (inter_grad,) = torch.autograd.grad(inter_log_d.sum(), feats)
    config = {"body": _case_config("body-disc", body.cfg, BODY_DISC_SEED),
              "interaction": _case_config("interaction-disc", inter.cfg, INTERACTION_DISC_SEED),
              "log_d": "log sigmoid(s); body s = sum_j w_j logit_j / 25; interaction s = its logit",
              "tolerance": "max|diff| <= 1e-4 * max|ref|"}
    _save(out_dir, "discriminators", config, body_rotmats=rot, body_logits=logits, body_score=score,
          body_log_d=log_d, body_grad=body_grad, inter_features=feats, inter_logit=inter_logit,
          inter_log_d=inter_log_d, inter_grad=inter_grad)


def rotations_case(out_dir):
    gen = torch.Generator().manual_seed(12)
    d6 = torch.randn(64, 6, generator=gen)
    # Rows 0..3: near the identity and near half-turns about x, y, z, so that every quaternion candidate
    # (argmax branch) and the small-angle neighbourhood are exercised.
    d6[0] = torch.tensor([1.0, 0.0, 0.0, 0.0, 1.0, 0.0]) + 1e-3 * torch.randn(6, generator=gen)
    d6[1] = torch.tensor([1.0, 0.0, 0.0, 0.0, -1.0, 0.05])
    d6[2] = torch.tensor([-1.0, 0.0, 0.05, 0.0, 1.0, 0.0])
    d6[3] = torch.tensor([-1.0, 0.05, 0.0, 0.0, -1.0, 0.0])
    d6 = d6.requires_grad_(True)
    rot = rm.rotation_6d_to_matrix(d6)
    quat = rm.matrix_to_quaternion(rot)
    aa = rm.matrix_to_axis_angle(rot)
    r = torch.randn(64, 3, generator=gen)
    (grad,) = torch.autograd.grad((aa * r).sum(), d6)
    branches = sorted(set(int(b) for b in quat.detach().abs().argmax(-1)))
    config = {"what": "rotation_6d_to_matrix -> matrix_to_quaternion (old pytorch3d) -> quaternion_to_axis_angle",
              "quaternion_candidates_used": branches, "tolerance": "1e-5 absolute on values, 1e-4 relative on grad_d6"}
    _save(out_dir, "rotations", config, d6=d6, rotmats=rot, quaternions=quat, axis_angle=aa, r=r, grad_d6=grad)


def synthetic_body_keypoints_fn():
    """keypoints(pose (N,22,3) axis-angle, betas (N,10), transl (N,3)) → (N,26,3) Halpe keypoints on the project's
    synthetic body (written by the C++ test: STACOM_WRITE_SYNTHETIC_BODY=DIR build/tests/test_body
    -tc="synthetic body: written*"), through the torch LBS of tools/reference/lbs_reference.py: axis-angle →
    batch_rodrigues → SMPL-X LBS of all vertices → dense Halpe regressor, as the release's guidance does.
    Returns (fn, fingerprint) or (None, reason)."""
    folder = os.environ.get("STACOM_SYNTHETIC_BODY_DIR")
    if not folder:
        return None, "STACOM_SYNTHETIC_BODY_DIR is not set"
    try:
        import lbs_reference as ref  # type: ignore
    except ImportError:
        return None, "tools/reference/lbs_reference.py is missing"
    folder = pathlib.Path(folder)
    with np.load(folder / "synthetic_smplx.npz", allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files}
    halpe = torch.from_numpy(np.load(folder / "synthetic_halpe.npy", allow_pickle=False).astype(np.float32))  # (26,V)
    body = ref.TorchBody(arrays)
    # The same fingerprint as tools/reference/fixtures_body.py, so the C++ test can detect a stale fixture.
    fingerprint = np.array([np.float64(arrays["v_template"]).sum(), np.float64(arrays["weights"]).sum(),
                            np.abs(np.float64(arrays["shapedirs"])).sum()], dtype=np.float32)

    def keypoints(pose, betas, transl):
        n = pose.shape[0]
        rotations = ref.batch_rodrigues(pose.reshape(-1, 3)).reshape(n, -1, 3, 3)        # (N,22,3,3)
        _, verts = body.forward(rotations, betas, transl)                                # (N,V,3), transl added
        return torch.einsum("kv,nvc->nkc", halpe, verts)

    return keypoints, fingerprint


def sampler_window():
    """The 32-frame window, the REDUCED model and the injected noise x0 shared by both sampler cases."""
    window = synthetic_window(SAMPLER_FRAMES, seed=21)
    gen = torch.Generator().manual_seed(22)
    window["x0"] = torch.randn(1, SAMPLER_FRAMES, 2, rm.FEATURE_DIM, generator=gen)
    del window["x"], window["t"]
    return window


def sampler_case(out_dir, window, keypoints_fn, with_contact: bool, fingerprint=None):
    model = mrw.build_test_model("velocity", "reduced", VELOCITY_SEED, window["global_mean"].numpy(),
                                 window["global_std"].numpy())
    with torch.no_grad():
        cond, obj_tokens = model.condition_process(window["obj_pose"], window["obj_bps"], window["contact_points"],
                                                   window["contact_valid"], window["contact_normals"])
    options = rm.SamplerOptions(steps=30, contact_weight=200.0 if with_contact else 0.0, smooth_weight=400.0)
    res = rm.guided_sample(model, window["x0"], cond, obj_tokens, window["obj_pose"], window["contact_points"],
                           window["contact_valid"], keypoints_fn if with_contact else None, options)
    name = "sampler_reduced" if with_contact else "sampler_smooth_reduced"
    config = _case_config("velocity", model.cfg, VELOCITY_SEED, sampler=dataclasses.asdict(options),
                          inputs="sampler_inputs.npz (x0 normalised noise, window, global_mean/global_std buffers)",
                          hand_order="default: slot 0 = Halpe 9 (left wrist)",
                          body_model=("the project's synthetic body (engine/body/synthetic_body.h) through "
                                      "tools/reference/lbs_reference.py; keypoints = dense Halpe regressor @ posed "
                                      "vertices; pose via axis-angle and batch_rodrigues") if with_contact
                          else "none (contact off)",
                          tolerance="out: max|diff| <= 1e-3 * max|ref|")
    arrays = dict(out=res.out, x_step1=res.x_steps[1], v_step0=res.v_steps[0])
    if with_contact:
        arrays["contact_grad_step0"] = res.contact_grads[0]
        arrays["body_fingerprint"] = fingerprint
        release_order = dataclasses.replace(options, release_hand_order=True)
        _, _, grad_release, _, _ = rm.guidance_step(model, window["x0"], 0, cond, obj_tokens, window["obj_pose"],
                                                    window["contact_points"], window["contact_valid"], keypoints_fn,
                                                    release_order)
        arrays["contact_grad_step0_release_order"] = grad_release
    else:
        arrays["smooth_grad_step1"] = res.smooth_grads[1]
    _save(out_dir, name, config, **arrays)


def guidance_step_case(out_dir, window):
    """One guidance step at x0, k = 10, of the paper-mode terms: the discriminator prior (REDUCED discriminators,
    seeds 3 and 4) on x_k, and the smoothness loss on x̂₁ = x_k + (1 − t_k)·f(x_k) with its gradient through the
    REDUCED velocity network."""
    k = 10
    model = mrw.build_test_model("velocity", "reduced", VELOCITY_SEED, window["global_mean"].numpy(),
                                 window["global_std"].numpy())
    body = mrw.build_test_model("body-disc", "reduced", BODY_DISC_SEED)
    inter = mrw.build_test_model("interaction-disc", "reduced", INTERACTION_DISC_SEED)
    with torch.no_grad():
        cond, obj_tokens = model.condition_process(window["obj_pose"], window["obj_bps"], window["contact_points"],
                                                   window["contact_valid"], window["contact_normals"])
    x = window["x0"]
    args = (cond, obj_tokens, window["obj_pose"], window["contact_points"], window["contact_valid"], None)
    prior_opts = rm.SamplerOptions(contact_weight=0.0, smooth_weight=0.0, prior_weight=1.0)
    _, _, _, _, prior_grad = rm.guidance_step(model, x, k, *args, prior_opts, None, body, inter)
    prior_value = rm.prior_log_d(x, model, body, inter)
    x1_opts = rm.SamplerOptions(contact_weight=0.0, guidance_target="x1_hat")
    v_network, v_guided, _, smooth_grad_x1hat, _ = rm.guidance_step(model, x, k, *args, x1_opts)
    t = rm.flow_time(k, 30)
    smooth_value_x1hat = rm.smooth_loss(x + (1.0 - t) * v_network)
    config = {"velocity": _case_config("velocity", model.cfg, VELOCITY_SEED),
              "body": _case_config("body-disc", body.cfg, BODY_DISC_SEED),
              "interaction": _case_config("interaction-disc", inter.cfg, INTERACTION_DISC_SEED),
              "inputs": "sampler_inputs.npz; state = x0; k = 10 of 30 (t = flow_time(10, 30))",
              "prior": "release_models.prior_log_d: mean body log D over frames/persons + mean interaction log D "
                       "over frames, de-normalised inputs",
              "smooth_x1hat": "smooth_loss(x + (1 - t) f(x)), gradient w.r.t. x through the network; "
                              "v_guided_x1hat = f(x) - 400*k/30 * that gradient",
              "tolerance": "max|diff| <= 1e-3 * max|ref|"}
    _save(out_dir, "guidance_step_reduced", config, prior_log_d=prior_value.reshape(1), prior_grad=prior_grad,
          smooth_loss_x1hat=smooth_value_x1hat.reshape(1), smooth_grad_x1hat=smooth_grad_x1hat,
          v_guided_x1hat=v_guided)


def generate(fixtures_root):
    torch.set_num_threads(max(1, min(2, torch.get_num_threads())))
    out_dir = pathlib.Path(fixtures_root) / "release"
    out_dir.mkdir(parents=True, exist_ok=True)
    window = synthetic_window(WINDOW_FRAMES, seed=20)
    _save(out_dir, "window_inputs", {"frames": WINDOW_FRAMES, "seed": 20, "t": "flow_time(12, 30)",
                                     "synthetic": True}, **window)
    velocity_case(out_dir, window, "reduced")
    velocity_case(out_dir, window, "full")
    contact_case(out_dir, window, "reduced")
    contact_case(out_dir, window, "full")
    discriminator_case(out_dir)
    rotations_case(out_dir)
    sampling = sampler_window()
    _save(out_dir, "sampler_inputs", {"frames": SAMPLER_FRAMES, "seed": 21, "x0_seed": 22, "synthetic": True},
          **sampling)
    sampler_case(out_dir, sampling, None, with_contact=False)
    guidance_step_case(out_dir, sampling)
    keypoints_fn, fingerprint = synthetic_body_keypoints_fn()
    if keypoints_fn is None:
        print(f"  release/sampler_reduced.npz kept as is ({fingerprint}; see synthetic_body_keypoints_fn)")
    else:
        sampler_case(out_dir, sampling, keypoints_fn, with_contact=True, fingerprint=fingerprint)


if __name__ == "__main__":
    generate(sys.argv[1] if len(sys.argv) > 1 else rm.REPO / "tests" / "fixtures")
