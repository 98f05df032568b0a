// engine/geometry/bps.cpp — BPS basis loading/generation, object normalisation, and the nearest-point
// search behind the features: a naive reference and blocked AVX2 / AVX-512 brute-force kernels
// (4 basis points × 8 or 16 sample points per step, samples in structure-of-arrays layout).
// The release's recipe (normalisation, basis generation) is summarised in docs/RELEASE_NETWORKS.md §5;
// the deltas convention (nearest point − basis point) is that of sergeyprokudin/bps (bps.encode).
#include "engine/geometry/bps.h"

#include <immintrin.h>
#include <omp.h>

#include <cmath>
#include <limits>
#include <stdexcept>
#include <vector>

#include "engine/geometry/sampling.h"
#include "kernels/cpu.h"
#include "weights_format/npy.h"

namespace stacom::geometry {

using wf::FormatError;

Tensor load_bps_basis(const std::string& path) {
  const wf::NpyArray array = wf::read_npy(path);
  if (array.dtype != wf::DType::f32 && array.dtype != wf::DType::f64)
    throw FormatError(path, "dtype", std::string("expected float32 or float64, got ") + wf::dtype_name(array.dtype));
  if (array.shape.size() != 2 || array.shape[1] != 3 || array.shape[0] < 1)
    throw FormatError(path, "shape", "expected (N, 3) with N ≥ 1, got " + array.shape_str());
  const std::vector<double> values = array.to_float64();
  Tensor basis({array.shape[0], 3});
  for (int64_t i = 0; i < array.shape[0]; ++i) {
    const Vec3 p{values[i * 3], values[i * 3 + 1], values[i * 3 + 2]};
    if (!is_finite(p)) throw FormatError(path, "basis[" + std::to_string(i) + "]", "non-finite value");
    // A basis lives in the unit ball; the slack admits float32 rounding of points on the sphere.
    if (norm(p) > 1.0 + 1e-5)
      throw FormatError(path, "basis[" + std::to_string(i) + "]",
                        "norm " + std::to_string(norm(p)) + " exceeds 1 (a BPS basis lies in the unit ball)");
    for (int k = 0; k < 3; ++k) basis.at(i, k) = float(p[k]);
  }
  return basis;
}

Tensor generate_bps_basis(int64_t count, Rng& rng) {
  if (count < 1) throw std::invalid_argument("generate_bps_basis: count must be ≥ 1");
  // basis: (count, 3). As in the release: all directions are drawn first, then all radii.
  Tensor basis({count, 3});
  std::vector<Vec3> directions(count);
  for (Vec3& d : directions) {
    d = {rng.normal(), rng.normal(), rng.normal()};
    d *= 1.0 / std::max(norm(d), 1e-8);
  }
  for (int64_t i = 0; i < count; ++i) {
    const double radius = std::cbrt(rng.uniform());
    for (int k = 0; k < 3; ++k) basis.at(i, k) = float(directions[i][k] * radius);
  }
  return basis;
}

NormalisedPoints normalise_points(const Tensor& points) {
  if (points.ndim() != 2 || points.dim(1) != 3 || points.dim(0) < 1)
    throw std::invalid_argument("normalise_points: expected (M, 3) with M ≥ 1, got " + points.shape().str());
  const int64_t m = points.dim(0);
  NormalisedPoints out;
  for (int64_t i = 0; i < m; ++i) out.centre += Vec3{points.at(i, 0), points.at(i, 1), points.at(i, 2)};
  out.centre *= 1.0 / double(m);
  double max_norm = 0;
  for (int64_t i = 0; i < m; ++i)
    max_norm = std::max(max_norm, norm(Vec3{points.at(i, 0), points.at(i, 1), points.at(i, 2)} - out.centre));
  out.scale = max_norm < 1e-6 ? 1.0 : max_norm;
  out.points = Tensor({m, 3});
  for (int64_t i = 0; i < m; ++i)
    for (int k = 0; k < 3; ++k) out.points.at(i, k) = float((points.at(i, k) - out.centre[k]) / out.scale);
  return out;
}

namespace {

// The reference loop on squared distances; bps_nearest_ref takes the square root at the end.
template <class T>
void nearest_squared_ref(const T* basis, int64_t n, const T* points, int64_t m, T* out_d2, int32_t* out_index) {
  for (int64_t b = 0; b < n; ++b) {
    T best = std::numeric_limits<T>::infinity();
    int32_t best_index = 0;
    for (int64_t j = 0; j < m; ++j) {
      const T dx = points[j * 3] - basis[b * 3];
      const T dy = points[j * 3 + 1] - basis[b * 3 + 1];
      const T dz = points[j * 3 + 2] - basis[b * 3 + 2];
      const T d2 = std::fma(dz, dz, std::fma(dy, dy, dx * dx));
      if (d2 < best) {  // strict: the first minimum wins
        best = d2;
        best_index = int32_t(j);
      }
    }
    out_d2[b] = best;
    out_index[b] = best_index;
  }
}

}  // namespace

template <class T>
void bps_nearest_ref(const T* basis, int64_t n, const T* points, int64_t m, T* out_distance, int32_t* out_index) {
  nearest_squared_ref<T>(basis, n, points, m, out_distance, out_index);
  for (int64_t b = 0; b < n; ++b) out_distance[b] = std::sqrt(out_distance[b]);
}
template void bps_nearest_ref<float>(const float*, int64_t, const float*, int64_t, float*, int32_t*);
template void bps_nearest_ref<double>(const double*, int64_t, const double*, int64_t, double*, int32_t*);

namespace {

// The samples as three coordinate arrays padded with NaN to a multiple of the vector width: a NaN
// distance never compares less, so padding is never chosen.
struct SoaPoints {
  std::vector<float> x, y, z;  // each (M_padded,)
  int64_t padded = 0;
};

SoaPoints to_soa(const float* points, int64_t m, int64_t width) {
  SoaPoints s;
  s.padded = (m + width - 1) / width * width;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  s.x.assign(s.padded, nan);
  s.y.assign(s.padded, nan);
  s.z.assign(s.padded, nan);
  for (int64_t j = 0; j < m; ++j) {
    s.x[j] = points[j * 3];
    s.y[j] = points[j * 3 + 1];
    s.z[j] = points[j * 3 + 2];
  }
  return s;
}

constexpr int kBasisBlock = 4;  // basis points per step: each sample load serves four distance rows

__attribute__((target("avx512f"))) void nearest_block_avx512(const float* basis_block, const SoaPoints& s,
                                                             float* best_d2_out, int32_t* best_index_out) {
  // basis_block: (4, 3); best_*_out: (4,)
  __m512 bx[kBasisBlock], by[kBasisBlock], bz[kBasisBlock], best[kBasisBlock];
  __m512i best_index[kBasisBlock];
  for (int b = 0; b < kBasisBlock; ++b) {
    bx[b] = _mm512_set1_ps(basis_block[b * 3]);
    by[b] = _mm512_set1_ps(basis_block[b * 3 + 1]);
    bz[b] = _mm512_set1_ps(basis_block[b * 3 + 2]);
    best[b] = _mm512_set1_ps(std::numeric_limits<float>::infinity());
    best_index[b] = _mm512_setzero_si512();
  }
  __m512i index = _mm512_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15);
  const __m512i step = _mm512_set1_epi32(16);
  for (int64_t j = 0; j < s.padded; j += 16) {
    const __m512 px = _mm512_loadu_ps(s.x.data() + j);
    const __m512 py = _mm512_loadu_ps(s.y.data() + j);
    const __m512 pz = _mm512_loadu_ps(s.z.data() + j);
    for (int b = 0; b < kBasisBlock; ++b) {
      const __m512 dx = _mm512_sub_ps(px, bx[b]);
      const __m512 dy = _mm512_sub_ps(py, by[b]);
      const __m512 dz = _mm512_sub_ps(pz, bz[b]);
      const __m512 d2 = _mm512_fmadd_ps(dz, dz, _mm512_fmadd_ps(dy, dy, _mm512_mul_ps(dx, dx)));
      const __mmask16 closer = _mm512_cmp_ps_mask(d2, best[b], _CMP_LT_OQ);
      best[b] = _mm512_mask_mov_ps(best[b], closer, d2);
      best_index[b] = _mm512_mask_mov_epi32(best_index[b], closer, index);
    }
    index = _mm512_add_epi32(index, step);
  }
  // Across lanes: the smallest value, and among equal values the smallest index (lane l holds the
  // first minimum of the indices ≡ l mod 16, so this is the global first minimum).
  for (int b = 0; b < kBasisBlock; ++b) {
    alignas(64) float values[16];
    alignas(64) int32_t indices[16];
    _mm512_store_ps(values, best[b]);
    _mm512_store_si512(reinterpret_cast<__m512i*>(indices), best_index[b]);
    float v = values[0];
    int32_t i = indices[0];
    for (int l = 1; l < 16; ++l)
      if (values[l] < v || (values[l] == v && indices[l] < i)) v = values[l], i = indices[l];
    best_d2_out[b] = v;
    best_index_out[b] = i;
  }
}

__attribute__((target("avx2,fma"))) void nearest_block_avx2(const float* basis_block, const SoaPoints& s,
                                                            float* best_d2_out, int32_t* best_index_out) {
  // basis_block: (4, 3); best_*_out: (4,)
  __m256 bx[kBasisBlock], by[kBasisBlock], bz[kBasisBlock], best[kBasisBlock];
  __m256i best_index[kBasisBlock];
  for (int b = 0; b < kBasisBlock; ++b) {
    bx[b] = _mm256_set1_ps(basis_block[b * 3]);
    by[b] = _mm256_set1_ps(basis_block[b * 3 + 1]);
    bz[b] = _mm256_set1_ps(basis_block[b * 3 + 2]);
    best[b] = _mm256_set1_ps(std::numeric_limits<float>::infinity());
    best_index[b] = _mm256_setzero_si256();
  }
  __m256i index = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
  const __m256i step = _mm256_set1_epi32(8);
  for (int64_t j = 0; j < s.padded; j += 8) {
    const __m256 px = _mm256_loadu_ps(s.x.data() + j);
    const __m256 py = _mm256_loadu_ps(s.y.data() + j);
    const __m256 pz = _mm256_loadu_ps(s.z.data() + j);
    for (int b = 0; b < kBasisBlock; ++b) {
      const __m256 dx = _mm256_sub_ps(px, bx[b]);
      const __m256 dy = _mm256_sub_ps(py, by[b]);
      const __m256 dz = _mm256_sub_ps(pz, bz[b]);
      const __m256 d2 = _mm256_fmadd_ps(dz, dz, _mm256_fmadd_ps(dy, dy, _mm256_mul_ps(dx, dx)));
      const __m256 closer = _mm256_cmp_ps(d2, best[b], _CMP_LT_OQ);
      best[b] = _mm256_blendv_ps(best[b], d2, closer);
      best_index[b] =
          _mm256_castps_si256(_mm256_blendv_ps(_mm256_castsi256_ps(best_index[b]), _mm256_castsi256_ps(index), closer));
    }
    index = _mm256_add_epi32(index, step);
  }
  for (int b = 0; b < kBasisBlock; ++b) {
    alignas(32) float values[8];
    alignas(32) int32_t indices[8];
    _mm256_store_ps(values, best[b]);
    _mm256_store_si256(reinterpret_cast<__m256i*>(indices), best_index[b]);
    float v = values[0];
    int32_t i = indices[0];
    for (int l = 1; l < 8; ++l)
      if (values[l] < v || (values[l] == v && indices[l] < i)) v = values[l], i = indices[l];
    best_d2_out[b] = v;
    best_index_out[b] = i;
  }
}

BpsKernel resolve(BpsKernel kernel) {
  if (kernel == BpsKernel::Auto) {
    // The engine-wide choice (kernels/cpu.h: the best ISA, or the one STACOM_ISA asks for).
    switch (active_isa()) {
      case Isa::Avx512:
        return BpsKernel::Avx512;
      case Isa::Avx2:
        return BpsKernel::Avx2;
      case Isa::Generic:
        return BpsKernel::Reference;
    }
  }
  if (!bps_kernel_available(kernel))
    throw std::invalid_argument("bps: the requested kernel is not supported by this CPU");
  return kernel;
}

void check_points(const Tensor& t, const char* what) {
  if (t.ndim() != 2 || t.dim(1) != 3 || t.dim(0) < 1)
    throw std::invalid_argument(std::string("bps: ") + what + " must be (N, 3) with N ≥ 1, got " + t.shape().str());
  if (t.dim(0) > INT32_MAX) throw std::invalid_argument(std::string("bps: too many ") + what);
}

}  // namespace

bool bps_kernel_available(BpsKernel kernel) {
  switch (kernel) {
    case BpsKernel::Auto:
    case BpsKernel::Reference:
      return true;
    case BpsKernel::Avx2:
      return isa_supported(Isa::Avx2);
    case BpsKernel::Avx512:
      return isa_supported(Isa::Avx512);
  }
  return false;
}

void bps_nearest(const Tensor& basis_in, const Tensor& points_in, BpsKernel kernel, Tensor* distances, Tensor* deltas,
                 std::vector<int32_t>* nearest) {
  check_points(basis_in, "basis");
  check_points(points_in, "points");
  const Tensor basis = basis_in.contiguous();    // (N, 3)
  const Tensor points = points_in.contiguous();  // (M, 3)
  const int64_t n = basis.dim(0), m = points.dim(0);
  std::vector<float> best_d2(n);       // (N,) squared distance before the square root
  std::vector<int32_t> best_index(n);  // (N,)
  const BpsKernel chosen = resolve(kernel);
  if (chosen == BpsKernel::Reference) {
    nearest_squared_ref<float>(basis.data(), n, points.data(), m, best_d2.data(), best_index.data());
  } else {
    const int width = chosen == BpsKernel::Avx512 ? 16 : 8;
    const SoaPoints soa = to_soa(points.data(), m, width);
    const int64_t blocks = (n + kBasisBlock - 1) / kBasisBlock;
#pragma omp parallel for schedule(static)
    for (int64_t blk = 0; blk < blocks; ++blk) {
      // The last block repeats its final basis point; the extra rows are computed and dropped.
      float block[kBasisBlock * 3];
      for (int b = 0; b < kBasisBlock; ++b) {
        const int64_t row = std::min(blk * kBasisBlock + b, n - 1);
        for (int k = 0; k < 3; ++k) block[b * 3 + k] = basis.data()[row * 3 + k];
      }
      float d2[kBasisBlock];
      int32_t idx[kBasisBlock];
      if (chosen == BpsKernel::Avx512)
        nearest_block_avx512(block, soa, d2, idx);
      else
        nearest_block_avx2(block, soa, d2, idx);
      for (int b = 0; b < kBasisBlock && blk * kBasisBlock + b < n; ++b) {
        best_d2[blk * kBasisBlock + b] = d2[b];
        best_index[blk * kBasisBlock + b] = idx[b];
      }
    }
  }
  if (distances) {
    *distances = Tensor({n});
    for (int64_t b = 0; b < n; ++b) distances->at(b) = std::sqrt(best_d2[b]);
  }
  if (deltas) {
    *deltas = Tensor({n, 3});
    for (int64_t b = 0; b < n; ++b)
      for (int k = 0; k < 3; ++k) deltas->at(b, k) = points.at(best_index[b], k) - basis.at(b, k);
  }
  if (nearest) *nearest = std::move(best_index);
}

Tensor bps_distances(const Tensor& basis, const Tensor& points, BpsKernel kernel) {
  Tensor d;
  bps_nearest(basis, points, kernel, &d, nullptr, nullptr);
  return d;
}

Tensor bps_deltas(const Tensor& basis, const Tensor& points, BpsKernel kernel) {
  Tensor d;
  bps_nearest(basis, points, kernel, nullptr, &d, nullptr);
  return d;
}

Tensor object_bps(const TriMesh& mesh, const Tensor& basis, Rng& rng, int64_t samples) {
  const SurfaceSamples drawn = sample_surface(mesh, samples, rng);
  return bps_distances(basis, normalise_points(drawn.points).points);
}

}  // namespace stacom::geometry
