#!/usr/bin/python3
"""tools/reference/make_random_weights.py — writes random-weight release-architecture models for tests.

Every parameter comes from the deterministic test-weight generator of docs/ARCHITECTURE.md §4 (a counter-based hash
of (seed, tensor name, element index) to a uniform value, scaled), which the C++ engine implements
identically, so that full-size weights never need to be committed: C++ tests regenerate them and compare
against fixtures that hold only inputs and outputs. Buffers are filled by the architecture: global_mean /
global_std from the release's statistics (../shared/data/stacom_test01/global_*_235.npy) when asked, else
mean 0 / std 1; sequence_pos_encoder.pe as docs/RELEASE_NETWORKS.md §1.4.3.

    /usr/bin/python3 tools/reference/make_random_weights.py --model velocity --size reduced --seed 1 --out DIR [--npz]
    /usr/bin/python3 tools/reference/make_random_weights.py --model all --size full --seed 1 --out DIR --release-stats

Generator (the same formula as tools/reference/test_weights.py and the C++ side; this file uses that module
when it exists and otherwise its own copy below):
  h = FNV-1a 64 of the UTF-8 tensor name (offset 0xcbf29ce484222325, prime 0x100000001b3)
  splitmix64(x): x += 0x9E3779B97F4A7C15; z = x; z = (z ^ (z >> 30))·0xBF58476D1CE4E5B9;
                 z = (z ^ (z >> 27))·0x94D049BB133111EB; return z ^ (z >> 31)          (all mod 2^64)
  element i (row-major): z = splitmix64((seed·0x9E3779B97F4A7C15) ^ h ^ (i·0xD1B54A32D192ED03))
  u = (z >> 40)·2^-24;  value = float32(offset) + float32(scale)·float32(2u − 1), in float32
  (offset, scale): rank ≥ 2 → (0, 1/sqrt(prod(shape[1:]))); rank 1 and name ending in "weight" → (1, 0.1);
  otherwise (0, 0.1).
"""
import argparse
import pathlib
import sys
from typing import Dict, Optional, Tuple

import numpy as np
import torch

HERE = pathlib.Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

import release_models as rm  # noqa: E402

MASK64 = (1 << 64) - 1
FNV_OFFSET = 0xCBF29CE484222325
FNV_PRIME = 0x100000001B3
GOLDEN = 0x9E3779B97F4A7C15
INDEX_MULT = 0xD1B54A32D192ED03


def fnv1a64(name: str) -> int:
    h = FNV_OFFSET
    for byte in name.encode("utf-8"):
        h ^= byte
        h = (h * FNV_PRIME) & MASK64
    return h


def _splitmix64(x: np.ndarray) -> np.ndarray:
    """x: uint64 array; numpy's uint64 arithmetic wraps mod 2^64, as the generator needs."""
    with np.errstate(over="ignore"):
        x = x + np.uint64(GOLDEN)
        z = (x ^ (x >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
        z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
        return z ^ (z >> np.uint64(31))


def offset_and_scale(name: str, shape: Tuple[int, ...]) -> Tuple[float, float]:
    if len(shape) >= 2:
        return 0.0, 1.0 / float(np.sqrt(float(np.prod(shape[1:]))))
    if name.endswith("weight"):
        return 1.0, 0.1
    return 0.0, 0.1


def _own_test_weight(seed: int, name: str, shape) -> np.ndarray:
    shape = tuple(int(s) for s in shape)
    count = int(np.prod(shape)) if shape else 1
    key = np.uint64(((seed * GOLDEN) & MASK64) ^ fnv1a64(name))
    with np.errstate(over="ignore"):
        index = np.arange(count, dtype=np.uint64) * np.uint64(INDEX_MULT)
    z = _splitmix64(key ^ index)
    u = (z >> np.uint64(40)).astype(np.float32) * np.float32(2.0 ** -24)   # exact: 24-bit integers
    offset, scale = offset_and_scale(name, shape)
    values = np.float32(offset) + np.float32(scale) * (np.float32(2.0) * u - np.float32(1.0))
    return values.astype(np.float32).reshape(shape)


try:  # the shared implementation, when the weights-format engineer's module is present
    from test_weights import test_weight as _shared_test_weight  # type: ignore
except Exception:  # noqa: BLE001 — absent or different API: use our own copy
    _shared_test_weight = None


def test_weight(seed: int, name: str, shape) -> np.ndarray:
    """The deterministic test tensor for (seed, name, shape), float32."""
    if _shared_test_weight is not None:
        return np.asarray(_shared_test_weight(seed, name, tuple(shape)), dtype=np.float32)
    return _own_test_weight(seed, name, shape)


# Buffers the architecture fills instead of the generator.
ARCHITECTURE_BUFFERS = ("global_mean", "global_std", "sequence_pos_encoder.pe")


def fill_test_weights(module: torch.nn.Module, seed: int) -> torch.nn.Module:
    """Overwrites every parameter of `module` with the generator's values; buffers stay as constructed
    (global_mean / global_std / pe are set by the architecture)."""
    with torch.no_grad():
        for name, param in module.named_parameters():
            param.copy_(torch.from_numpy(test_weight(seed, name, tuple(param.shape))))
        for name, buf in module.named_buffers():
            if name not in ARCHITECTURE_BUFFERS:
                raise ValueError(f"buffer {name} has no rule for test weights")
    return module.eval()


def release_stats(data_dir: Optional[pathlib.Path] = None) -> Tuple[np.ndarray, np.ndarray]:
    """The release's 235-d normalisation statistics from ../shared/data/stacom_test01 (or data_dir)."""
    data_dir = data_dir or (rm.REPO.parent / "shared" / "data" / "stacom_test01")
    mean = np.load(data_dir / "global_mean_235.npy").astype(np.float32)
    std = np.load(data_dir / "global_std_235.npy").astype(np.float32)
    if mean.shape != (235,) or std.shape != (235,):
        raise ValueError(f"{data_dir}: global_mean/std must be (235,), got {mean.shape}, {std.shape}")
    return mean, std


SIZES = {
    "velocity": {"full": rm.FULL_VELOCITY, "reduced": rm.REDUCED_VELOCITY},
    "contact": {"full": rm.FULL_CONTACT, "reduced": rm.REDUCED_CONTACT},
    "body-disc": {"full": rm.FULL_BODY_DISC, "reduced": rm.REDUCED_BODY_DISC},
    "interaction-disc": {"full": rm.FULL_INTERACTION_DISC, "reduced": rm.REDUCED_INTERACTION_DISC},
}


def build_test_model(kind: str, size: str, seed: int, mean=None, std=None) -> torch.nn.Module:
    cfg = SIZES[kind][size]
    if kind == "velocity":
        module = rm.VelocityTransformer(cfg, None if mean is None else torch.from_numpy(mean),
                                        None if std is None else torch.from_numpy(std))
    elif kind == "contact":
        module = rm.ContactPointGenerator(cfg)
    elif kind == "body-disc":
        module = rm.AMPDiscriminator(cfg)
    else:
        module = rm.InteractionAMPDiscriminator(cfg)
    return fill_test_weights(module, seed)


def state_dict_numpy(module: torch.nn.Module) -> Dict[str, np.ndarray]:
    return {k: v.detach().cpu().numpy().astype(np.float32) for k, v in module.state_dict().items()}


def main(argv=None) -> int:
    import convert_checkpoint as cc  # the manifest writer lives beside the converter

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model", choices=list(SIZES) + ["all"], default="all")
    parser.add_argument("--size", choices=["full", "reduced"], default="reduced")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--out", required=True, help="output folder; one subfolder per model with --model all")
    parser.add_argument("--npz", action="store_true", help="write one .npz per model instead of a folder")
    parser.add_argument("--release-stats", action="store_true",
                        help="velocity model: use ../shared/data/stacom_test01/global_*_235.npy (default mean 0, std 1)")
    args = parser.parse_args(argv)
    if args.seed < 0 or args.seed > (1 << 64) - 1:
        parser.error("--seed must be in [0, 2^64)")
    kinds = list(SIZES) if args.model == "all" else [args.model]
    mean = std = None
    if args.release_stats:
        mean, std = release_stats()
    out = pathlib.Path(args.out)
    for kind in kinds:
        module = build_test_model(kind, args.size, args.seed, mean, std)
        target = out / f"{kind}-{args.size}" if len(kinds) > 1 else out
        provenance = {"source": "random test weights", "generator": "stacom test-weight hash (weights_format/SPEC.md section 8)",
                      "seed": args.seed, "script": "tools/reference/make_random_weights.py",
                      "statistics": "release global_*_235.npy" if mean is not None else "mean 0, std 1",
                      "trained": False}
        path = cc.write_model(target, kind, module, provenance, as_npz=args.npz)
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
