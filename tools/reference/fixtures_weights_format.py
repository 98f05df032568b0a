#!/usr/bin/python3
"""tools/reference/fixtures_weights_format.py — small .npy/.npz files written by NumPy itself, for
the weights_format reader tests (tests/weights_format/test_npy.cpp and test_npz.cpp).

Every array's values follow a formula of its flat C-order index i that the C++ test recomputes, so
the test checks the reader against NumPy's writer, never against our own output:
  floats:  (i % 17) * 0.5 - 4        (exact in float16)
  signed:  i * 7 - 20
  uint8:   (i * 7) % 256
  uint16:  (i * 1000) % 65536
  bool:    i % 3 == 0
Run:  /usr/bin/python3 tools/reference/fixtures_weights_format.py [OUT_DIR]
(make_fixtures.py calls generate(out_dir) with tests/fixtures/weights_format.)
"""
import os
import sys

import numpy as np


def values(dtype, shape):
    n = int(np.prod(shape, dtype=np.int64))
    i = np.arange(n, dtype=np.int64)
    kind = np.dtype(dtype).kind
    if kind == "f":
        v = (i % 17) * 0.5 - 4
    elif kind == "i":
        v = i * 7 - 20
    elif kind == "u" and np.dtype(dtype).itemsize == 1:
        v = (i * 7) % 256
    elif kind == "u":
        v = (i * 1000) % 65536
    elif kind == "b":
        v = i % 3 == 0
    else:
        raise ValueError(dtype)
    return v.astype(dtype).reshape(shape)


def save(path, array, version=None):
    with open(path, "wb") as f:
        np.lib.format.write_array(f, array, version=version, allow_pickle=False)


def generate(out_dir):
    os.makedirs(out_dir, exist_ok=True)
    p = lambda name: os.path.join(out_dir, name)
    # One file per dtype, format 1.0, shape (3, 5).
    for code in ["<f4", "<f8", "<f2", "<i4", "<i8", "|u1", "|b1", "<u2"]:
        save(p("dtype_%s.npy" % code[1:]), values(code, (3, 5)), version=(1, 0))
    # Format versions 2.0 and 3.0 (3.0 = UTF-8 header text; NumPy accepts it for any array).
    save(p("version2_f4.npy"), values("<f4", (2, 3, 4)), version=(2, 0))
    save(p("version3_f4.npy"), values("<f4", (2, 3, 4)), version=(3, 0))
    # Fortran order (column-major bytes on disk) and big-endian bytes.
    np.save(p("fortran_f4.npy"), np.asfortranarray(values("<f4", (3, 4, 5))))
    np.save(p("bigendian_f8.npy"), values(">f8", (4, 3)))
    np.save(p("bigendian_i4.npy"), values(">i4", (7,)))
    # Scalars, empty arrays and a rank-5 array (motion.npz holds 5-D arrays).
    np.save(p("scalar_f4.npy"), values("<f4", ()))
    np.save(p("empty_f4.npy"), values("<f4", (0, 3)))
    np.save(p("rank5_f4.npy"), values("<f4", (2, 1, 3, 1, 2)))
    # Archives: stored (np.savez) and deflate (np.savez_compressed) members.
    np.savez(p("stored.npz"), alpha=values("<f4", (4, 4)), beta=values("<i8", (5,)), gamma=values("|u1", (10,)))
    np.savez_compressed(p("deflate.npz"), alpha=values("<f4", (64, 33)), beta=values("<f2", (9,)))
    # Like the official SMPL-X .npz: a pickled object array beside numeric ones (never unpickled by us).
    np.savez(p("pickled.npz"), numbers=values("<f4", (6,)),
             joint2num=np.array([{"pelvis": 0, "left_hip": 1}], dtype=object))
    # The test-weight generator's NumPy twin (tools/reference/test_weights.py) for the bit-identity test.
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    import test_weights
    test_weights.generate_fixture(p("test_weights.npz"))
    # A tiny model written by weights_io.py, as a folder and as an .npz: float32 tensors from the
    # test-weight generator (seed 7), a float16 and a bfloat16 copy of "proj.weight", and statistics.
    import weights_io
    proj = test_weights.test_weight(7, "proj.weight", (3, 4))
    tensors = {
        "proj.weight": proj,
        "proj.bias": test_weights.test_weight(7, "proj.bias", (3,)),
        "norm.weight": test_weights.test_weight(7, "norm.weight", (4,)),
        "proj_half.weight": proj.astype(np.float16),
        "proj_bf16.weight": weights_io.BFloat16.from_float32(proj),
        "mean": values("<f4", (4,)),
        "std": np.full((4,), 2.0, np.float32),
        "steps": np.array([30], np.int64),
    }
    config = {"d_in": 4, "d_out": 3, "activation": "gelu_erf", "eps": 1e-5}
    provenance = {"source": "tools/reference/fixtures_weights_format.py", "seed": 7, "trained": False}
    for as_npz in (False, True):
        weights_io.write_weights(p("tiny_weights"), "test-mlp", config, tensors, {"mean": "mean", "std": "std"},
                                 provenance, as_npz=as_npz)


if __name__ == "__main__":
    here = os.path.dirname(os.path.abspath(__file__))
    default = os.path.join(here, "..", "..", "tests", "fixtures", "weights_format")
    generate(sys.argv[1] if len(sys.argv) > 1 else default)
