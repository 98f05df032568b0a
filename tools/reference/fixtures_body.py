"""tools/reference/fixtures_body.py — PyTorch parity fixtures of the SMPL-X body forward (tests/fixtures/body/).

generate(root) writes, below root/body/:
  random_model.npz   a small random model in the SMPL-X file layout, written by numpy (float64 arrays, int64
                     faces, kintree root entry 4294967295 as in the official files, non-zero posedirs,
                     non-zero hand means), so the C++ loader reads a file it did not write;
  random_parity.npz  inputs, torch outputs and torch input gradients on that model:
      d6 (N, 22, 6), betas (N, 10), transl (N, 3), regressor (K, V) dense keypoint regressor,
      rj (N, 55, 3), rk (N, K, 3), rv (N, V, 3) weights of the loss  L = Σ rj·joints + Σ rk·keypoints + Σ rv·verts,
      for mode in {matrix, release}:  <mode>_joints, <mode>_keypoints, <mode>_verts,
                                      <mode>_dd6, <mode>_dbetas, <mode>_dtransl   (torch.autograd.grad)
      "matrix":  6D → matrix → body;   "release": 6D → matrix → axis-angle (old PyTorch3D) → batch_rodrigues → body
  synthetic_parity.npz  the same on the project's synthetic body with its Halpe regressor (N = 1), made only
                     when the folder holding the C++-written model is given:
                         STACOM_WRITE_SYNTHETIC_BODY=DIR build/tests/test_body -tc="synthetic body: written*"
                         STACOM_SYNTHETIC_BODY_DIR=DIR /usr/bin/python3 tools/reference/make_fixtures.py --only body
                     (DIR then holds synthetic_smplx.npz and synthetic_halpe.npy). Its key `fingerprint` (sums of
                     v_template, weights, |shapedirs|) lets the C++ test detect a fixture made from an older generator.
All outputs come from torch (tools/reference/lbs_reference.py), never from the C++ engine.
"""
import os
import pathlib
import sys

import numpy as np
import torch

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
import lbs_reference as ref  # noqa: E402

SMPLX_PARENTS = [-1, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 9, 9, 12, 13, 14, 16, 17, 18, 19, 15, 15, 15,
                 20, 25, 26, 20, 28, 29, 20, 31, 32, 20, 34, 35, 20, 37, 38,
                 21, 40, 41, 21, 43, 44, 21, 46, 47, 21, 49, 50, 21, 52, 53]


def random_model(rng, V=64, K=5):
    J = 55
    P = 9 * (J - 1)
    v_template = rng.normal(0, 0.3, (V, 3))
    faces = rng.integers(0, V, (20, 3)).astype(np.int64)
    jreg = rng.random((J, V)) * (rng.random((J, V)) < 0.1)
    jreg[np.arange(J), rng.integers(0, V, J)] += 1.0
    jreg /= jreg.sum(1, keepdims=True)
    weights = np.zeros((V, J))
    for v in range(V):
        js = rng.choice(J, 3, replace=False)
        weights[v, js] = rng.random(3) + 0.1
    weights /= weights.sum(1, keepdims=True)
    posedirs = rng.normal(0, 0.05, (V, 3, P)) * (rng.random((V, 3, P)) < 0.1)
    shapedirs = rng.normal(0, 0.05, (V, 3, 20))
    kintree = np.stack([np.array(SMPLX_PARENTS, dtype=np.int64), np.arange(J, dtype=np.int64)])
    kintree[0, 0] = 4294967295  # what the official files hold for the root
    model = {
        "v_template": v_template, "f": faces, "J_regressor": jreg, "kintree_table": kintree,
        "weights": weights, "posedirs": posedirs, "shapedirs": shapedirs,
        "hands_componentsl": np.eye(45), "hands_componentsr": np.eye(45),
        "hands_meanl": rng.normal(0, 0.3, 45), "hands_meanr": rng.normal(0, 0.3, 45),
    }
    regressor = (rng.random((K, V)) * (rng.random((K, V)) < 0.1)).astype(np.float32)
    regressor[np.arange(K), rng.integers(0, V, K)] += 0.5
    regressor /= regressor.sum(1, keepdims=True)
    return model, regressor


def parity(model_arrays, regressor, seed, N):
    body = ref.TorchBody(model_arrays)
    V = body.v_template.shape[0]
    K = regressor.shape[0]
    g = torch.Generator().manual_seed(seed)
    d6 = torch.randn(N, 22, 6, generator=g)
    betas = torch.randn(N, 10, generator=g)
    transl = torch.randn(N, 3, generator=g)
    rj = torch.randn(N, 55, 3, generator=g)
    rk = torch.randn(N, K, 3, generator=g)
    rv = torch.randn(N, V, 3, generator=g)
    reg = torch.from_numpy(regressor)
    out = {"d6": d6, "betas": betas, "transl": transl, "regressor": reg, "rj": rj, "rk": rk, "rv": rv}
    for mode in ("matrix", "release"):
        x6 = d6.clone().requires_grad_(True)
        b = betas.clone().requires_grad_(True)
        t = transl.clone().requires_grad_(True)
        R = ref.rotation_6d_to_matrix(x6)                                  # (N, 22, 3, 3)
        if mode == "release":
            aa = ref.matrix_to_axis_angle(R).reshape(-1, 3)
            R = ref.batch_rodrigues(aa).reshape(N, 22, 3, 3)
        joints, verts = body.forward(R, b, t)
        keypoints = torch.einsum("kv,nvc->nkc", reg, verts)
        loss = (rj * joints).sum() + (rk * keypoints).sum() + (rv * verts).sum()
        dd6, db, dt = torch.autograd.grad(loss, (x6, b, t))
        out.update({f"{mode}_joints": joints, f"{mode}_keypoints": keypoints, f"{mode}_verts": verts,
                    f"{mode}_dd6": dd6, f"{mode}_dbetas": db, f"{mode}_dtransl": dt})
    return {k: np.ascontiguousarray(v.detach().numpy().astype(np.float32)) for k, v in out.items()}


def generate(root):
    out_dir = pathlib.Path(root) / "body"
    out_dir.mkdir(parents=True, exist_ok=True)
    torch.set_num_threads(1)
    rng = np.random.default_rng(20261214)
    model, regressor = random_model(rng)
    np.savez_compressed(out_dir / "random_model.npz", **model)
    np.savez_compressed(out_dir / "random_parity.npz", **parity(model, regressor, seed=5, N=4))
    print("  wrote body/random_model.npz, body/random_parity.npz")

    folder = os.environ.get("STACOM_SYNTHETIC_BODY_DIR")
    if not folder:
        print("  body/synthetic_parity.npz kept as is (set STACOM_SYNTHETIC_BODY_DIR to regenerate it)")
        return
    with np.load(pathlib.Path(folder) / "synthetic_smplx.npz") as z:
        arrays = {k: z[k] for k in z.files}
    reg = np.load(pathlib.Path(folder) / "synthetic_halpe.npy").astype(np.float32)
    data = parity(arrays, reg, seed=9, N=1)
    data["fingerprint"] = np.array([np.float64(arrays["v_template"]).sum(), np.float64(arrays["weights"]).sum(),
                                    np.abs(np.float64(arrays["shapedirs"])).sum()], dtype=np.float32)
    np.savez_compressed(out_dir / "synthetic_parity.npz", **data)
    print("  wrote body/synthetic_parity.npz")


if __name__ == "__main__":
    generate(pathlib.Path(sys.argv[1]) if len(sys.argv) > 1 else
             pathlib.Path(__file__).resolve().parent.parent.parent / "tests" / "fixtures")
