"""tools/reference/fixtures_ops_dense.py — PyTorch parity fixtures for the dense op families.

Each case builds the op from torch's own modules/functions (nn.Linear, torch.matmul, broadcasting
arithmetic, torch.cat / index_select / permute, sum / mean, F.gelu, F.silu, F.relu, F.leaky_relu,
torch.sigmoid, torch.tanh, F.logsigmoid, F.conv1d / nn.Conv1d, F.mse_loss, F.l1_loss and the release's
two sinusoidal embeddings written with torch ops as the release writes them), runs it on seeded inputs
and stores tests/fixtures/kernels/<case>.npz with:
  the inputs (x, or a and b), the constants (weight, bias, index, ...)
  y                  the forward output
  r                  seeded random weights of the scalar loss  loss = Σ y·r  (absent for scalar outputs:
                     there loss = y)
  d<input>           d(loss)/d(input) from torch.autograd.grad (dx, da, db, dt)
Float arrays are float32; index lists are int64. Sizes are small (the whole set is ~100 KB).
Run through tools/reference/make_fixtures.py (or directly: python3 fixtures_ops_dense.py [root]).
"""
import math
import pathlib
import sys

import numpy as np
import torch
import torch.nn.functional as F


def _np(v):
    if isinstance(v, torch.Tensor):
        v = v.detach().cpu().numpy()
    v = np.asarray(v)
    return np.ascontiguousarray(v.astype(np.int64 if v.dtype.kind in "iu" else np.float32))


def _save(out_dir, name, **arrays):
    path = out_dir / f"{name}.npz"
    np.savez(path, **{k: _np(v) for k, v in arrays.items()})
    print(f"  wrote {path.name}")


def _loss_grads(y, inputs, seed):
    """loss = Σ y·r with r ~ N(0,1) seeded (or loss = y for a 0-D y); returns r and the input gradients."""
    if y.dim() == 0:
        r = None
        loss = y
    else:
        gen = torch.Generator().manual_seed(seed)
        r = torch.randn(y.shape, generator=gen, dtype=torch.float32)
        loss = (y * r).sum()
    grads = torch.autograd.grad(loss, inputs)
    return r, grads


def _randn(shape, seed, scale=1.0, offset=0.0):
    gen = torch.Generator().manual_seed(seed)
    return (offset + scale * torch.randn(shape, generator=gen, dtype=torch.float32)).requires_grad_(True)


def _with_r(arrays, r):
    if r is not None:
        arrays["r"] = r
    return arrays


# --- linear and matmul ------------------------------------------------------------------------------

def _linear_case(out_dir, name, x_shape, in_f, out_f, bias, seed):
    torch.manual_seed(seed)
    lin = torch.nn.Linear(in_f, out_f, bias=bias)
    x = _randn(x_shape, seed + 1, scale=2.0)
    y = lin(x)
    r, (dx,) = _loss_grads(y, [x], seed + 2)
    arrays = dict(x=x, weight=lin.weight, y=y, dx=dx)
    if bias:
        arrays["bias"] = lin.bias
    _save(out_dir, name, **_with_r(arrays, r))


def _matmul_case(out_dir, name, a_shape, b_shape, ta, tb, seed):
    a = _randn(a_shape, seed)
    b = _randn(b_shape, seed + 1)
    y = torch.matmul(a.transpose(-1, -2) if ta else a, b.transpose(-1, -2) if tb else b)
    r, (da, db) = _loss_grads(y, [a, b], seed + 2)
    _save(out_dir, name, **_with_r(dict(a=a, b=b, y=y, da=da, db=db, transpose=np.array([int(ta), int(tb)])), r))


# --- elementwise --------------------------------------------------------------------------------------

def _binary_case(out_dir, name, op, a_shape, b_shape, seed):
    a = _randn(a_shape, seed, scale=3.0)
    if op == "div":  # keep the divisor away from 0: |b| in [0.5, 2.5]
        gen = torch.Generator().manual_seed(seed + 1)
        mag = 0.5 + 2.0 * torch.rand(b_shape, generator=gen)
        sign = torch.where(torch.rand(b_shape, generator=gen) < 0.5, -1.0, 1.0)
        b = (mag * sign).requires_grad_(True)
    else:
        b = _randn(b_shape, seed + 1, scale=3.0)
    y = {"add": torch.add, "sub": torch.sub, "mul": torch.mul, "div": torch.div}[op](a, b)
    r, (da, db) = _loss_grads(y, [a, b], seed + 2)
    _save(out_dir, name, **_with_r(dict(a=a, b=b, y=y, da=da, db=db), r))


def _unary_case(out_dir, name, fn, x, seed, p=0.0):
    x = x.detach().clone().requires_grad_(True)
    y = fn(x)
    r, (dx,) = _loss_grads(y, [x], seed)
    _save(out_dir, name, **_with_r(dict(x=x, y=y, dx=dx, p=np.array([p], dtype=np.float32)), r))


def _activation_inputs(seed):
    # A spread of ordinary values plus tails where the activations saturate.
    gen = torch.Generator().manual_seed(seed)
    x = 3.0 * torch.randn(13, 37, generator=gen)
    x[0, :8] = torch.tensor([-30.0, -12.0, -6.0, -1e-4, 0.0, 1e-4, 6.0, 30.0])
    return x


# --- conv1d ---------------------------------------------------------------------------------------------

def _conv1d_case(out_dir, name, n, cin, length, cout, k, stride, padding, dilation, bias, seed):
    torch.manual_seed(seed)
    conv = torch.nn.Conv1d(cin, cout, k, stride=stride, padding=padding, dilation=dilation, bias=bias)
    x = _randn((n, cin, length), seed + 1)
    y = conv(x)
    r, (dx,) = _loss_grads(y, [x], seed + 2)
    arrays = dict(x=x, weight=conv.weight, y=y, dx=dx,
                  params=np.array([stride, padding, dilation], dtype=np.int64))
    if bias:
        arrays["bias"] = conv.bias
    _save(out_dir, name, **_with_r(arrays, r))


# --- sinusoidal embeddings (docs/RELEASE_NETWORKS.md §1.4) ------------------------------------------------

def _positional_encoding(max_len, d):
    # model/utils.py PositionalEncoding: interleaved sin/cos, float32.
    pe = torch.zeros(max_len, d)
    position = torch.arange(0, max_len, dtype=torch.float).unsqueeze(1)
    div_term = torch.exp(torch.arange(0, d, 2).float() * (-math.log(10000.0) / d))
    pe[:, 0::2] = torch.sin(position * div_term)
    pe[:, 1::2] = torch.cos(position * div_term)
    return pe


def _timestep_embedding(t, dim):
    # SinusoidalPosEmb(dim): all sines, then all cosines.
    half = dim // 2
    f = math.log(10000) / (half - 1)
    f = torch.exp(torch.arange(half) * -f)
    e = t[:, None] * f[None, :]
    return torch.cat((e.sin(), e.cos()), dim=-1)


def generate(root):
    out_dir = pathlib.Path(root) / "kernels"
    out_dir.mkdir(parents=True, exist_ok=True)

    # Linear: a 2-D batch, a 3-D batch (rows flattened), no bias.
    _linear_case(out_dir, "linear_2d", (7, 33), 33, 17, True, seed=101)
    _linear_case(out_dir, "linear_3d", (2, 5, 64), 64, 48, True, seed=102)
    _linear_case(out_dir, "linear_nobias", (3, 19), 19, 5, False, seed=103)

    # Batched matmul: plain, both transposes, a shared 2-D right operand over a 4-D batch.
    _matmul_case(out_dir, "matmul_batched", (3, 5, 7), (3, 7, 4), False, False, seed=111)
    _matmul_case(out_dir, "matmul_transposed", (2, 7, 5), (2, 4, 7), True, True, seed=112)
    _matmul_case(out_dir, "matmul_trans_b", (2, 6, 9), (2, 11, 9), False, True, seed=114)
    _matmul_case(out_dir, "matmul_shared_b", (2, 3, 5, 6), (6, 4), False, False, seed=113)

    # Broadcasting arithmetic: same shape, (T, D) with (D), (B, T, D) with (B, 1, D), (T, 1) with (1, D).
    _binary_case(out_dir, "binary_add_trailing", "add", (6, 10), (10,), seed=121)
    _binary_case(out_dir, "binary_sub_same", "sub", (4, 9), (4, 9), seed=122)
    _binary_case(out_dir, "binary_mul_middle", "mul", (2, 5, 8), (2, 1, 8), seed=123)
    _binary_case(out_dir, "binary_div_outer", "div", (7, 1), (1, 6), seed=124)
    _binary_case(out_dir, "binary_mul_scalar_left", "mul", (1,), (3, 4, 5), seed=125)

    gen = torch.Generator().manual_seed(131)
    plain = 2.0 * torch.randn(9, 11, generator=gen)
    positive = 0.05 + 4.0 * torch.rand(9, 11, generator=gen)
    _unary_case(out_dir, "unary_exp", torch.exp, plain, seed=132)
    _unary_case(out_dir, "unary_log", torch.log, positive, seed=133)
    _unary_case(out_dir, "unary_sqrt", torch.sqrt, positive, seed=134)
    _unary_case(out_dir, "unary_square", torch.square, plain, seed=135)
    _unary_case(out_dir, "unary_reciprocal", torch.reciprocal, positive, seed=136)
    _unary_case(out_dir, "unary_clamp_min", lambda v: torch.clamp_min(v, 0.3), plain, seed=137, p=0.3)
    _unary_case(out_dir, "unary_abs", torch.abs, plain, seed=138)
    _unary_case(out_dir, "unary_neg", torch.neg, plain, seed=139)
    _unary_case(out_dir, "unary_scale", lambda v: v * -1.75, plain, seed=140, p=-1.75)

    # Activations.
    xa = _activation_inputs(151)
    _unary_case(out_dir, "act_gelu_erf", lambda v: F.gelu(v, approximate="none"), xa, seed=152)
    _unary_case(out_dir, "act_gelu_tanh", lambda v: F.gelu(v, approximate="tanh"), xa, seed=153)
    _unary_case(out_dir, "act_silu", F.silu, xa, seed=154)
    _unary_case(out_dir, "act_relu", F.relu, xa, seed=155)
    _unary_case(out_dir, "act_leaky_relu", lambda v: F.leaky_relu(v, 0.2), xa, seed=156, p=0.2)
    _unary_case(out_dir, "act_sigmoid", torch.sigmoid, xa, seed=157)
    _unary_case(out_dir, "act_tanh", torch.tanh, xa, seed=158)
    _unary_case(out_dir, "act_log_sigmoid", F.logsigmoid, xa, seed=159)
    # GELU on the velocity network's FFN width, ordinary magnitudes.
    _unary_case(out_dir, "act_gelu_erf_1024", lambda v: F.gelu(v), 1.5 * torch.randn(2, 1024, generator=gen), seed=160)

    # Reductions (shape (4, 6, 5)): over a middle dim, the last dim with keepdim, everything.
    x = _randn((4, 6, 5), 171, scale=2.0)
    for name, fn, dim, keep in [("reduce_sum_dim1", torch.sum, 1, False), ("reduce_mean_last_keep", torch.mean, -1, True),
                                ("reduce_sum_dim0", torch.sum, 0, False)]:
        y = fn(x, dim=dim, keepdim=keep)
        r, (dx,) = _loss_grads(y, [x], 172)
        _save(out_dir, name, **_with_r(dict(x=x, y=y, dx=dx, params=np.array([dim, int(keep)])), r))
    for name, fn in [("reduce_sum_all", torch.sum), ("reduce_mean_all", torch.mean)]:
        y = fn(x)
        _, (dx,) = _loss_grads(y, [x], 0)
        _save(out_dir, name, x=x, y=y, dx=dx)

    # Shape ops.
    a = _randn((2, 3, 4), 181)
    b = _randn((2, 5, 4), 182)
    c = _randn((2, 1, 4), 183)
    y = torch.cat([a, b, c], dim=1)
    r, (da, db, dc) = _loss_grads(y, [a, b, c], 184)
    _save(out_dir, "shape_concat_dim1", a=a, b=b, c=c, y=y, r=r, da=da, db=db, dc=dc)
    x = _randn((3, 4, 5, 6), 185)
    y = x.permute(2, 0, 3, 1).contiguous()
    r, (dx,) = _loss_grads(y, [x], 186)
    _save(out_dir, "shape_permute_2031", x=x, y=y, r=r, dx=dx, order=np.array([2, 0, 3, 1]))
    y = x[:, 1:3, :, 2:5]
    r, (dx,) = _loss_grads(y, [x], 187)
    _save(out_dir, "shape_slice_two_dims", x=x, y=y, r=r, dx=dx)
    idx = torch.tensor([4, 0, 4, 2, 4, 1], dtype=torch.int64)  # repeated indices accumulate in backward
    y = torch.index_select(x, 2, idx)
    r, (dx,) = _loss_grads(y, [x], 188)
    _save(out_dir, "shape_index_select_dim2", x=x, y=y, r=r, dx=dx, index=idx)

    # conv1d: the general path (stride, padding, dilation) and the kernel-1 (pointwise) path.
    _conv1d_case(out_dir, "conv1d_general", 2, 5, 23, 4, 3, stride=2, padding=1, dilation=2, bias=True, seed=191)
    _conv1d_case(out_dir, "conv1d_k5_pad2", 1, 3, 16, 6, 5, stride=1, padding=2, dilation=1, bias=False, seed=192)
    _conv1d_case(out_dir, "conv1d_pointwise", 2, 9, 21, 32, 1, stride=1, padding=0, dilation=1, bias=True, seed=193)

    # Sinusoidal embeddings: rows of the release's positional table (max_len 5000, d 512) at the window's
    # positions and at the far end, and the time embedding SinusoidalPosEmb(256) on flow times in [0, 1)
    # plus larger values.
    positions = torch.tensor([0, 1, 2, 3, 31, 64, 126, 127, 128, 1000, 4999], dtype=torch.int64)
    _save(out_dir, "embed_positional_5000x512", positions=positions, y=_positional_encoding(5000, 512)[positions])
    t = torch.tensor([0.0, 1.0 / 30.0, 0.5, 0.9666666, 3.0, 17.25], dtype=torch.float32).requires_grad_(True)
    y = _timestep_embedding(t, 256)
    r, (dt,) = _loss_grads(y, [t], 201)
    _save(out_dir, "embed_timestep_256", t=t, y=y, r=r, dt=dt)

    # Losses.
    a = _randn((6, 9), 211, scale=2.0)
    b = _randn((6, 9), 212, scale=2.0)
    for name, fn, red in [("loss_mse_mean", F.mse_loss, "mean"), ("loss_mse_sum", F.mse_loss, "sum"),
                          ("loss_l1_mean", F.l1_loss, "mean"), ("loss_l1_sum", F.l1_loss, "sum")]:
        y = fn(a, b, reduction=red)
        _, (da, db) = _loss_grads(y, [a, b], 0)
        _save(out_dir, name, a=a, b=b, y=y, da=da, db=db)


if __name__ == "__main__":
    generate(pathlib.Path(sys.argv[1]) if len(sys.argv) > 1 else
             pathlib.Path(__file__).resolve().parent.parent.parent / "tests" / "fixtures")
