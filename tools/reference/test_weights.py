#!/usr/bin/python3
"""tools/reference/test_weights.py — the deterministic test-weight generator of weights_format/SPEC.md,
in NumPy; bit-identical to weights_format/test_weights.cpp (tests/weights_format/test_test_weights.cpp
checks the C++ output against a fixture this module wrote).

    test_weight(seed, name, shape) -> np.ndarray float32

value(i) = float32(offset) + float32(scale) * float32(2u - 1), every operation in float32, with
u = (z >> 40) * 2^-24 and z = splitmix64((seed * GOLDEN) ^ fnv1a64(name) ^ (i * INDEX_MULT)) mod 2^64.
"""
import numpy as np

FNV_OFFSET = 0xCBF29CE484222325
FNV_PRIME = 0x100000001B3
GOLDEN = 0x9E3779B97F4A7C15
INDEX_MULT = 0xD1B54A32D192ED03
MASK64 = (1 << 64) - 1


def fnv1a64(name: str) -> int:
    h = FNV_OFFSET
    for byte in name.encode("utf-8"):
        h = ((h ^ byte) * FNV_PRIME) & MASK64
    return h


def splitmix64(x: np.ndarray) -> np.ndarray:
    """x: uint64 array. NumPy's uint64 arithmetic wraps mod 2^64 (overflow warnings silenced)."""
    with np.errstate(over="ignore"):
        x = x + np.uint64(GOLDEN)
        z = (x ^ (x >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
        z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
        return z ^ (z >> np.uint64(31))


def offset_and_scale(name: str, shape) -> tuple:
    """(offset, scale) as float32: rank >= 2 -> (0, 1/sqrt(prod(shape[1:]))) computed in double;
    rank 1 named '...weight' (LayerNorm gamma) -> (1, 0.1); anything else -> (0, 0.1)."""
    shape = tuple(int(s) for s in shape)
    if len(shape) >= 2:
        fan_in = 1.0
        for s in shape[1:]:
            fan_in *= float(s)
        return np.float32(0.0), np.float32(1.0 / np.sqrt(fan_in) if fan_in > 0 else 0.0)
    if len(shape) == 1 and name.endswith("weight"):
        return np.float32(1.0), np.float32(0.1)
    return np.float32(0.0), np.float32(0.1)


def test_weight(seed: int, name: str, shape) -> np.ndarray:
    """The test tensor (seed, name, shape) as float32 in C order."""
    shape = tuple(int(s) for s in shape)
    if seed < 0 or seed > MASK64:
        raise ValueError("seed must be in [0, 2^64)")
    count = 1
    for s in shape:
        if s < 0:
            raise ValueError("negative extent in %r" % (shape,))
        count *= s
    key = np.uint64(((seed * GOLDEN) & MASK64) ^ fnv1a64(name))
    with np.errstate(over="ignore"):
        index = np.arange(count, dtype=np.uint64) * np.uint64(INDEX_MULT)
    z = splitmix64(key ^ index)
    u = (z >> np.uint64(40)).astype(np.float32) * np.float32(2.0 ** -24)  # exact
    centred = np.float32(2.0) * u - np.float32(1.0)                        # exact, float32
    offset, scale = offset_and_scale(name, shape)
    scaled = (scale * centred).astype(np.float32)                          # one float32 rounding
    values = (offset + scaled).astype(np.float32)                          # one float32 rounding
    assert values.dtype == np.float32
    return values.reshape(shape)


# Names and shapes of the committed fixture tests/fixtures/weights_format/test_weights.npz.
FIXTURE_TENSORS = [
    ("blocks.0.attn.in_proj_weight", (12, 4)),   # rank 2: scale 1/sqrt(4)
    ("blocks.0.attn.in_proj_bias", (12,)),       # bias: (0, 0.1)
    ("blocks.0.norm1.weight", (7,)),             # LayerNorm gamma: (1, 0.1)
    ("conv.weight", (3, 5, 7)),                  # rank 3: 1/sqrt(35) is not exact in float32
    ("query_embed", (4, 33)),
    ("scalar_gain", ()),
    ("héllo.wörld", (5,)),                       # non-ASCII: FNV-1a runs over UTF-8 bytes
]
FIXTURE_SEEDS = [0, 1, 12345, (1 << 64) - 1]


def generate_fixture(path):
    """Writes test_weights.npz: key "<seed>|<name>" for every fixture seed and tensor."""
    entries = {}
    for seed in FIXTURE_SEEDS:
        for name, shape in FIXTURE_TENSORS:
            entries["%d|%s" % (seed, name)] = test_weight(seed, name, shape)
    np.savez(path, **entries)


if __name__ == "__main__":
    import os
    import sys
    here = os.path.dirname(os.path.abspath(__file__))
    out = sys.argv[1] if len(sys.argv) > 1 else os.path.join(here, "..", "..", "tests", "fixtures", "weights_format", "test_weights.npz")
    generate_fixture(out)
    print("wrote", out)
