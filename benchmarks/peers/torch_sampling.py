#!/usr/bin/python3
"""benchmarks/peers/torch_sampling.py — the torch eager peers of stacom-bench's guided-sampling cases.

The reference sampler of tools/reference/release_models.py (guidance_step / guided_sample: network velocity under
torch.no_grad(), contact and smoothness gradients w.r.t. the state by torch.autograd, 200 / 400·k/K weights, the
contact gradient mask) with the full-size velocity network and the C++ test models' weights (seed 1), on the
inputs stacom-bench wrote: inputs.npz (obj_pose (T,4,4), obj_bps (1024,), contact_points (T,2,2,3), contact_valid
(T,2,2), x0 (1,T,2,235) normalised, global_mean / global_std (235,), k (1,), steps (1,)) and the project's synthetic
body (synthetic_smplx.npz in the SMPL-X layout, synthetic_halpe.npy its dense (26,V) Halpe regressor).

--mode step   one guided step at k (network velocity + masked contact gradient + smoothness gradient);
--mode run    the complete K-step guided run (identity stage hook).
--body joints the keypoints of the contact loss as stacom computes them: only the vertices the Halpe regressor
              touches are skinned (joint positions from the precomputed joint-regressed template and shape
              directions, forward kinematics over the tree level by level, pose correctives skipped when the
              model's posedirs are all zero, as ours);
--body mesh   the release's way: the full SMPL-X forward of every vertex (shape, joint regression from the
              shaped mesh, pose correctives, per-joint transform chain, skinning) and the dense regressor.
Both give the same keypoints (checked on a few bodies before timing) and go through torch autograd for ∂L_c/∂x.

    /usr/bin/python3 benchmarks/peers/torch_sampling.py --mode step --body joints --inputs DIR --threads 1

Prints one JSON line {reps, median_s, min_s, max_s, kernel, peak_rss_mb, base_rss_mb}.
"""
import sys

import peer_common as pc

np = None  # numpy, imported after peer_common.import_torch has set OpenBLAS's environment


def add_arguments(parser):
    parser.add_argument("--mode", choices=["step", "run"], required=True)
    parser.add_argument("--body", choices=["joints", "mesh"], required=True)


def load_body(folder):
    with np.load(folder / "synthetic_smplx.npz", allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files}
    halpe = np.load(folder / "synthetic_halpe.npy", allow_pickle=False).astype(np.float32)   # (26,V)
    return arrays, halpe


def full_mesh_keypoints(torch, ref, arrays, halpe):
    """keypoints(pose (N,22,3) axis-angle, betas (N,10), transl (N,3)) → (N,26,3), every vertex skinned."""
    body = ref.TorchBody(arrays)
    regressor = torch.from_numpy(halpe)                                        # (26,V)

    def keypoints(pose, betas, transl):
        n = pose.shape[0]
        rotations = ref.batch_rodrigues(pose.reshape(-1, 3)).reshape(n, -1, 3, 3)     # (N,22,3,3)
        _, verts = body.forward(rotations, betas, transl)                             # (N,V,3)
        return torch.einsum("kv,nvc->nkc", regressor, verts)

    return keypoints


def joints_only_keypoints(torch, ref, arrays, halpe):
    """The same function skinning only the S vertices with a non-zero Halpe weight (S = 153 on SMPL-X)."""
    body = ref.TorchBody(arrays)
    subset = np.nonzero(np.any(halpe != 0, axis=0))[0]                        # (S,) sorted vertex ids
    idx = torch.from_numpy(subset.astype(np.int64))
    regressor = torch.from_numpy(np.ascontiguousarray(halpe[:, subset]))       # (26,S)
    v_template = body.v_template[idx]                                          # (S,3)
    shapedirs = body.shapedirs[idx]                                            # (S,3,B)
    weights = body.weights[idx]                                                # (S,J)
    J = body.num_joints
    V = body.v_template.shape[0]
    posedirs = None                                                            # (P, S·3), or None when all zero
    if bool(body.posedirs.abs().max() > 0):
        posedirs = body.posedirs.reshape(-1, V, 3)[:, idx].reshape(body.posedirs.shape[0], -1)
    # The rest joints as a function of betas only: J_template + J_shapedirs·β (what the C++ model precomputes).
    j_template = body.J_regressor @ body.v_template                           # (J,3)
    j_shapedirs = torch.einsum("jv,vkb->jkb", body.J_regressor, body.shapedirs)   # (J,3,B)
    parents = body.parents
    depth = [0] * J
    for j in range(1, J):
        depth[j] = depth[parents[j]] + 1
    levels = []                                                                # (joints, their parents) per depth ≥ 1
    for d in range(1, max(depth) + 1):
        ids = [j for j in range(J) if depth[j] == d]
        levels.append((torch.tensor(ids), torch.tensor([parents[j] for j in ids])))
    eye = torch.eye(3)
    bottom_row = torch.tensor([0.0, 0.0, 0.0, 1.0])

    def keypoints(pose, betas, transl):
        n = pose.shape[0]
        given = ref.batch_rodrigues(pose.reshape(-1, 3)).reshape(n, -1, 3, 3)        # (N,22,3,3)
        R = torch.cat([given, body.default_rotations[given.shape[1]:][None].expand(n, -1, -1, -1)], dim=1)  # (N,J,3,3)
        nb = betas.shape[1]
        rest = j_template[None] + torch.einsum("nb,jkb->njk", betas, j_shapedirs[:, :, :nb])   # (N,J,3)
        parent_rest = torch.cat([torch.zeros(n, 1, 3), rest[:, parents[1:]]], dim=1)
        local = torch.cat([torch.cat([R, (rest - parent_rest)[..., None]], dim=-1),
                           bottom_row.expand(n, J, 1, 4)], dim=-2)                     # (N,J,4,4)
        G = local
        for ids, par in levels:                                                        # G_j = G_parent · local_j
            G = G.index_copy(1, ids, torch.matmul(G[:, par], local[:, ids]))
        Rg, tg = G[:, :, :3, :3], G[:, :, :3, 3]                                       # (N,J,3,3), (N,J,3)
        A = torch.cat([Rg, (tg - torch.matmul(Rg, rest[..., None])[..., 0])[..., None]], dim=-1)   # (N,J,3,4)
        M = torch.einsum("sj,njab->nsab", weights, A)                                  # (N,S,3,4)
        v = v_template[None] + torch.einsum("nb,skb->nsk", betas, shapedirs[:, :, :nb])   # (N,S,3)
        if posedirs is not None:
            v = v + ((R[:, 1:] - eye).reshape(n, -1) @ posedirs).reshape(n, -1, 3)
        verts = torch.matmul(M[..., :3], v[..., None])[..., 0] + M[..., 3] + transl[:, None]   # (N,S,3)
        return torch.einsum("ks,nsc->nkc", regressor, verts)

    return keypoints


def check_same_keypoints(torch, fn, reference_fn, gen):
    """fn must reproduce the full-mesh keypoints on random bodies (else the peer would time something else)."""
    pose = torch.randn(6, 22, 3, generator=gen) * 0.5
    betas = torch.randn(6, 10, generator=gen)
    transl = torch.randn(6, 3, generator=gen)
    with torch.no_grad():
        ours, ref = fn(pose, betas, transl), reference_fn(pose, betas, transl)
    err = float((ours - ref).abs().max() / ref.abs().max())
    if not err <= 1e-5:
        raise RuntimeError(f"joints-only keypoints differ from the full-mesh ones: max rel diff {err:.3g}")


def main() -> int:
    args = pc.parse_args(__doc__, add_arguments)
    torch = pc.import_torch(args.threads)
    if torch is None:
        return 0
    global np
    import numpy
    np = numpy
    import lbs_reference as ref
    import release_models as rm

    base_rss = pc.reset_peak_rss()
    inputs = pc.load_inputs(args.inputs)
    arrays, halpe = load_body(args.inputs)
    keypoints = full_mesh_keypoints(torch, ref, arrays, halpe)
    if args.body == "joints":
        joints_fn = joints_only_keypoints(torch, ref, arrays, halpe)
        check_same_keypoints(torch, joints_fn, keypoints, torch.Generator().manual_seed(5))
        keypoints = joints_fn
    model = pc.test_velocity_model("full", 1, args.cache, inputs["global_mean"], inputs["global_std"])
    obj_pose = inputs["obj_pose"][None]                                       # (1,T,4,4)
    points = inputs["contact_points"][None]                                   # (1,T,2,2,3)
    valid = inputs["contact_valid"][None]                                     # (1,T,2,2)
    with torch.no_grad():
        cond, obj_tokens = model.condition_process(obj_pose, inputs["obj_bps"][None], points, valid)
    x0 = inputs["x0"]                                                         # (1,T,2,235)
    k, steps = int(inputs["k"][0]), int(inputs["steps"][0])
    options = rm.SamplerOptions(steps=steps, record_steps=False)

    if args.mode == "step":
        def work():
            rm.guidance_step(model, x0, k, cond, obj_tokens, obj_pose, points, valid, keypoints, options)
    else:
        def work():
            rm.guided_sample(model, x0, cond, obj_tokens, obj_pose, points, valid, keypoints, options)

    kernel = pc.kernel_name(torch, args.threads) + (", joints-only skinning" if args.body == "joints"
                                                    else ", full-mesh skinning")
    pc.report(pc.time_work(work, args), kernel, base_rss)
    return 0


if __name__ == "__main__":
    sys.exit(main())
