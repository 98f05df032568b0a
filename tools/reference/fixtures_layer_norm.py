"""tools/reference/fixtures_layer_norm.py — PyTorch parity fixtures for layer norm and softmax.

Each case builds the op from torch's own module/function (nn.LayerNorm, F.softmax), runs it on seeded
inputs and stores, as tests/fixtures/kernels/<case>.npz:
  x                  the input
  gamma, beta        the affine parameters (affine layer-norm cases only)
  y                  the forward output
  r                  the seeded random weights of the scalar loss  loss = Σ y·r
  dx                 d(loss)/dx from torch.autograd.grad
Everything is stored as float32. The inputs and parameters are drawn in float32; y and dx are then
computed by the same torch module/function in float64 from those float32 values, so the fixture holds
the op's exact result rather than torch's float32 rounding of it (torch's float32 LayerNorm is itself
7e-5·max|y| off on rows with a large mean, more than the 1e-5 the parity tests require).
Run through tools/reference/make_fixtures.py (or directly).
"""
import pathlib

import numpy as np
import torch
import torch.nn.functional as F


def _save(out_dir, name, **arrays):
    path = out_dir / f"{name}.npz"
    np.savez(path, **{k: np.ascontiguousarray(v.detach().cpu().numpy().astype(np.float32)) for k, v in arrays.items()})
    print(f"  wrote {path.name}")


def _loss_grad(y, x, seed):
    gen = torch.Generator().manual_seed(seed)
    r = torch.randn(y.shape, generator=gen, dtype=torch.float32)
    (dx,) = torch.autograd.grad((y * r.to(y.dtype)).sum(), x)
    return r, dx


def _layer_norm_case(out_dir, name, rows, d, eps, affine, offset, scale, seed):
    gen = torch.Generator().manual_seed(seed)
    x32 = offset + scale * torch.randn(rows, d, generator=gen)
    x = x32.double().requires_grad_(True)
    ln = torch.nn.LayerNorm(d, eps=eps, elementwise_affine=affine)
    arrays = {}
    if affine:
        with torch.no_grad():  # non-trivial γ, β so that the affine part is tested
            ln.weight.copy_(1.0 + 0.5 * torch.randn(d, generator=gen))
            ln.bias.copy_(0.5 * torch.randn(d, generator=gen))
        arrays["gamma"] = ln.weight
        arrays["beta"] = ln.bias
    y = ln.double()(x)
    r, dx = _loss_grad(y, x, seed + 1000)
    _save(out_dir, name, x=x, y=y, r=r, dx=dx, **arrays)


def _softmax_case(out_dir, name, rows, n, scale, seed, neg_inf_every=0):
    gen = torch.Generator().manual_seed(seed)
    x = scale * torch.randn(rows, n, generator=gen)
    if neg_inf_every:
        # -inf entries (masked keys) must give exactly 0 probability; never a whole row.
        x[:, ::neg_inf_every] = float("-inf")
    x = x.double().requires_grad_(True)
    y = F.softmax(x, dim=-1)
    r, dx = _loss_grad(y, x, seed + 1000)
    # The gradient at -inf entries is 0 in torch; store the input with -inf as is.
    _save(out_dir, name, x=x, y=y, r=r, dx=dx)


def generate(root):
    out_dir = pathlib.Path(root) / "kernels"
    out_dir.mkdir(parents=True, exist_ok=True)
    torch.manual_seed(0)
    # Layer norm: the release's widths (512 in the velocity network, 1024 in the contact BPS projection,
    # 12 for its pose projection), affine eps 1e-5 and AdaLN's non-affine eps 1e-6.
    _layer_norm_case(out_dir, "layer_norm_affine_512", rows=4, d=512, eps=1e-5, affine=True, offset=0.0, scale=1.0,
                     seed=11)
    _layer_norm_case(out_dir, "layer_norm_affine_1024", rows=2, d=1024, eps=1e-5, affine=True, offset=0.3, scale=2.0,
                     seed=12)
    _layer_norm_case(out_dir, "layer_norm_affine_12", rows=5, d=12, eps=1e-5, affine=True, offset=0.0, scale=1.0,
                     seed=13)
    _layer_norm_case(out_dir, "layer_norm_plain_512", rows=4, d=512, eps=1e-6, affine=False, offset=0.0, scale=1.0,
                     seed=14)
    # Large mean, small spread: a one-pass E[x²] − E[x]² variance would lose every digit here.
    _layer_norm_case(out_dir, "layer_norm_plain_offset_256", rows=3, d=256, eps=1e-6, affine=False, offset=1000.0,
                     scale=0.5, seed=15)
    # Softmax over the last dimension: ordinary rows, rows of very large logits (stability), masked entries.
    _softmax_case(out_dir, "softmax_129", rows=6, n=129, scale=3.0, seed=21)
    _softmax_case(out_dir, "softmax_large_17", rows=5, n=17, scale=1e3, seed=22)
    _softmax_case(out_dir, "softmax_masked_33", rows=4, n=33, scale=2.0, seed=23, neg_inf_every=4)


if __name__ == "__main__":
    generate(pathlib.Path(__file__).resolve().parent.parent.parent / "tests" / "fixtures")
