#!/usr/bin/python3
"""tools/reference/fixtures_motion_features.py — parity fixtures for the motion feature extractor
(engine/metrics/motion_features.h, tests/metrics/test_motion_features.cpp): a seeded random MotionFeatures
(motion_features.py) in the weights format, a two-person joint sequence, and what PyTorch computes from it — the
canonical per-frame input (float64) and the 64-d feature (the module in float64 on the float32 weights).

Writes tests/fixtures/motion_features/: weights.npz, joints.npy (T, 2, 22, 3), inputs.npy (T, 138),
features.npy (64,).
"""
import pathlib

import numpy as np
import torch

import motion_features as mf
import weights_io

FRAMES = 40


def generate(root):
    out = pathlib.Path(root) / "motion_features"
    out.mkdir(parents=True, exist_ok=True)
    torch.manual_seed(1234)
    model = mf.MotionFeatures()
    with torch.no_grad():
        model.input_mean.copy_(torch.randn(mf.FRAME_DIM) * 0.3)
        model.input_std.copy_(torch.rand(mf.FRAME_DIM) + 0.5)
    tensors = {k: v.detach().float().numpy() for k, v in model.state_dict().items()}
    weights_io.write_weights(out / "weights.npz", "stacom-motion-features", {"frame_dim": mf.FRAME_DIM},
                             tensors, provenance={"source": "tools/reference/fixtures_motion_features.py",
                                                  "trained": False}, as_npz=True)
    rng = np.random.default_rng(99)
    drift = 0.02 * np.arange(FRAMES)[:, None, None, None] * np.array([1.0, 0.0, 0.5])           # (T,1,1,3)
    pelvis = np.array([[-0.6, 0.9, 0.2], [0.7, 0.9, -0.3]])[None, :, None, :]                  # (1,2,1,3)
    offsets = rng.normal(0, 0.25, (1, 2, mf.JOINTS, 3))
    offsets[:, :, 0] = 0.0
    joints = pelvis + offsets + drift + rng.normal(0, 0.01, (FRAMES, 2, mf.JOINTS, 3))
    inputs = mf.frame_features(joints).astype(np.float64)
    inputs64 = mf.frame_features_float64(joints)
    model64 = mf.MotionFeatures().double()
    model64.load_state_dict({k: torch.from_numpy(v).double() for k, v in tensors.items()})
    with torch.no_grad():
        feature = model64.features(torch.from_numpy(inputs64)[None])[0].numpy()
    np.save(out / "joints.npy", joints)
    np.save(out / "inputs.npy", inputs64)
    np.save(out / "features.npy", feature)
    assert np.allclose(inputs, inputs64, atol=1e-5)
