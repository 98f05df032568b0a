// kernels/gemm/gemm_generic.cpp — the portable GEMM kernels for baseline x86-64 (SSE2): plain
// loops over a 4×8 register tile (8 xmm accumulators) that the compiler vectorises, scalar packing.
// Also the fallback on any CPU without AVX2 + FMA.
#include <iterator>

#include "kernels/gemm/gemm_internal.h"
#include "kernels/gemm/gemm_pack.h"

namespace stacom::gemm_detail {

namespace {

template <int MR, int NR>
constexpr GemmKernel make_generic_kernel(const char* name, int kc, int mc) {
  GemmKernel k{};
  k.name = name;
  k.isa = Isa::Generic;
  k.mr = MR;
  k.nr = NR;
  k.kc = kc;
  k.mc = mc;
  k.pack_a = pack_a_panels<MR, panel_from_rows_scalar<MR>>;
  k.pack_b = pack_b_panels<NR, panel_from_rows_scalar<NR>>;
  k.micro = micro_kernel_portable<MR, NR>;
  k.micro_strided_a = micro_kernel_portable_strided_a<MR, NR>;
  k.micro_dual = micro_kernel_portable_dual<MR, NR>;
  k.pack_a_sum = pack_a_sum_panels<MR, panel_from_rows_scalar<MR>>;
  k.small = gemm_small<4>;
  return k;
}

constexpr GemmKernel kGenericKernels[] = {
    make_generic_kernel<4, 8>("gemm_f32_generic_4x8", 256, 256),
};

}  // namespace

const GemmKernel& gemm_kernel_generic() { return kGenericKernels[0]; }

std::span<const GemmKernel> gemm_kernel_variants_generic() {
  return {std::begin(kGenericKernels), std::end(kGenericKernels)};
}

}  // namespace stacom::gemm_detail
