"""tools/reference/fixtures_geometry.py — PyTorch/NumPy parity fixtures for engine/geometry.

Writes tests/fixtures/geometry/:
  bps_torch.npz       the release's BPS recipe computed with torch's own functions:
                        basis (256, 3)     numpy default_rng(42): normal directions normalised (norm floored
                                           at 1e-8), radii random()^(1/3) — the recipe of docs/RELEASE_NETWORKS.md §5
                                           at a reduced size
                        points (1000, 3)   raw object points: an anisotropic, off-centre box surface sample
                        normalised (1000, 3)  (points − mean) / max norm   (torch.mean, torch.linalg.norm)
                        distances (256,)   torch.cdist(basis, normalised).min(dim=1) values
                        nearest (256,)     its argmin (int64)
                        deltas (256, 3)    normalised[nearest] − basis
  orthonormalise.npz  nearest rotations from torch.linalg.svd (U·Vᵀ) for perturbed rotations:
                        poses (12, 4, 4) float64 inputs (rotations plus uniform noise of 1e-3..2e-2)
                        rotations (12, 3, 3) float64 expected rotation blocks
Run through tools/reference/make_fixtures.py, or directly: /usr/bin/python3 fixtures_geometry.py [root].
"""
import pathlib
import sys

import numpy as np
import torch


def _bps(out_dir):
    rng = np.random.default_rng(42)
    n = 256
    d = rng.normal(size=(n, 3))
    d = d / np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-8)
    r = rng.random(n) ** (1.0 / 3.0)
    basis = (d * r[:, None]).astype(np.float32)

    # Points on the surface of a 0.5 × 0.3 × 0.8 box centred at (1, −2, 0.5): pick a face by area, then
    # a uniform point on it.
    half = np.array([0.25, 0.15, 0.4])
    centre = np.array([1.0, -2.0, 0.5])
    m = 1000
    areas = np.array([half[1] * half[2], half[0] * half[2], half[0] * half[1]]).repeat(2)
    face = rng.choice(6, size=m, p=areas / areas.sum())
    u = rng.uniform(-1.0, 1.0, size=(m, 3))
    axis = face // 2
    sign = np.where(face % 2 == 0, -1.0, 1.0)
    u[np.arange(m), axis] = sign
    points = (centre + u * half).astype(np.float32)

    p = torch.from_numpy(points).double()  # in double, rounded to float32 once at the end (as the engine does)
    centred = p - torch.mean(p, dim=0)
    scale = torch.linalg.norm(centred, dim=1).max()
    scale = scale if scale >= 1e-6 else torch.tensor(1.0, dtype=torch.float64)
    normalised = (centred / scale).float()
    b = torch.from_numpy(basis)
    dist = torch.cdist(b.double(), normalised.double())  # double: the fixture is the exact answer
    values, nearest = dist.min(dim=1)
    deltas = normalised[nearest] - b
    np.savez(out_dir / "bps_torch.npz", basis=basis, points=points, normalised=normalised.numpy(),
             distances=values.float().numpy(), nearest=nearest.numpy().astype(np.int64), deltas=deltas.numpy())
    print("  wrote bps_torch.npz")


def _orthonormalise(out_dir):
    rng = np.random.default_rng(7)
    poses = np.zeros((12, 4, 4))
    rotations = np.zeros((12, 3, 3))
    for t in range(12):
        q = torch.from_numpy(rng.normal(size=4))
        q = q / torch.linalg.norm(q)
        w, x, y, z = q.tolist()
        rot = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
        magnitude = [1e-3, 3e-3, 1e-2, 2e-2][t % 4]  # errors max|RᵀR − I| between 1e-4 and 0.1
        noisy = rot + magnitude * rng.uniform(-1.0, 1.0, size=(3, 3))
        poses[t, :3, :3] = noisy
        poses[t, :3, 3] = rng.normal(size=3)
        poses[t, 3, 3] = 1.0
        U, S, Vh = torch.linalg.svd(torch.from_numpy(noisy))
        rotations[t] = (U @ Vh).numpy()
    np.savez(out_dir / "orthonormalise.npz", poses=poses, rotations=rotations)
    print("  wrote orthonormalise.npz")


def generate(root):
    out_dir = pathlib.Path(root) / "geometry"
    out_dir.mkdir(parents=True, exist_ok=True)
    _bps(out_dir)
    _orthonormalise(out_dir)


if __name__ == "__main__":
    generate(sys.argv[1] if len(sys.argv) > 1 else pathlib.Path(__file__).resolve().parent.parent.parent / "tests" / "fixtures")
