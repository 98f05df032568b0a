// engine/geometry/bps.h — basis point sets (Prokopenko et al. 2019) as the StaCOM release uses them
// (docs/RELEASE_NETWORKS.md §5): a fixed basis of N points in the unit ball; the object's surface samples
// are centred on their mean and divided by their largest norm; the feature is, per basis point, the
// distance to the nearest normalised sample (or, in the "deltas" variant, the vector to it).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "engine/geometry/mesh.h"
#include "engine/geometry/vec3.h"
#include "engine/random.h"
#include "kernels/tensor.h"

namespace stacom::geometry {

// basis: (N, 3) float32 from a .npy file (float32 or float64, shape (N, 3), finite, every point with
// norm ≤ 1 + 1e-5). Throws wf::FormatError naming the file.
Tensor load_bps_basis(const std::string& path);
// basis: (N, 3), uniform in the unit ball, from our generator: direction = normalised standard normal
// triple (norm floored at 1e-8), radius = u^(1/3), the release's recipe with our Rng instead of
// numpy's default_rng (so it is not numpy's basis; the converter writes that one).
Tensor generate_bps_basis(int64_t count, Rng& rng);

struct NormalisedPoints {
  Tensor points;  // (M, 3) (p − centre) / scale
  Vec3 centre;    // mean of the input points
  double scale;   // largest norm of the centred points, or 1 when that is below 1e-6
};
// The release's object normalisation. points: (M, 3), M ≥ 1. Sums in double.
NormalisedPoints normalise_points(const Tensor& points);

// Which implementation the nearest-neighbour search uses. Auto follows kernels/cpu.h's active_isa()
// (the best this CPU supports, or what STACOM_ISA asks for).
enum class BpsKernel { Auto, Reference, Avx2, Avx512 };
bool bps_kernel_available(BpsKernel kernel);

// Per basis point the Euclidean distance to the nearest point: basis (N, 3), points (M, 3) → (N,).
// Brute force over all pairs (exact), in float32 like the release's contact-model path. Every kernel
// computes d² = fma(dz, dz, fma(dy, dy, dx·dx)) and keeps the first minimum, so all kernels return
// bitwise the same result. Parallel over basis points (one thread per output element): the result
// does not depend on the thread count.
Tensor bps_distances(const Tensor& basis, const Tensor& points, BpsKernel kernel = BpsKernel::Auto);
// Deltas variant: (N, 3), the nearest point minus the basis point.
Tensor bps_deltas(const Tensor& basis, const Tensor& points, BpsKernel kernel = BpsKernel::Auto);
// Both at once, with the nearest index per basis point: nearest (N,) may be null.
void bps_nearest(const Tensor& basis, const Tensor& points, BpsKernel kernel, Tensor* distances, Tensor* deltas,
                 std::vector<int32_t>* nearest);

// The release's object feature (docs/RELEASE_NETWORKS.md §3 _compute_obj_bps, §5): `samples` fresh
// surface samples drawn from `rng`, normalised, then the distance from each basis point → (N,).
Tensor object_bps(const TriMesh& mesh, const Tensor& basis, Rng& rng, int64_t samples = 4096);

// The naive reference: the same arithmetic in T (float for parity with the kernels, double for
// checking them). basis: (N, 3), points: (M, 3), row-major; out_distance (N,), out_index (N,).
template <class T>
void bps_nearest_ref(const T* basis, int64_t n, const T* points, int64_t m, T* out_distance, int32_t* out_index);

}  // namespace stacom::geometry
