// benchmarks/cases/bench_geometry.cpp — object geometry at the sizes the pipeline uses:
//   bps_1024x4096[_avx2|_ref]   BPS distances: 1024 basis points (the release's seed-42 basis from
//                               ../shared/data when present, else our seeded one) to 4096 normalised
//                               surface samples of box001 (or of a unit sphere), brute force;
//   sdf_box001_10k              signed distance (BVH closest point + hierarchical winding number,
//                               β = 2) of 10,000 points uniform in 1.2 × box001's bounding box;
//   udf_box001_10k              the unsigned distance alone for the same points.
// Setup (mesh loading, sampling, BVH build) is outside the timed work.
#include <filesystem>
#include <memory>

#include "benchmarks/harness.h"
#include "engine/geometry/bps.h"
#include "engine/geometry/mesh_distance.h"
#include "engine/geometry/sampling.h"
#include "engine/random.h"

namespace {

using namespace stacom;
using namespace stacom::bench;
using namespace stacom::geometry;

std::string shared_file(const std::string& rel) {
  const std::string path = std::string(STACOM_SHARED_DATA_DIR) + "/" + rel;
  return std::filesystem::exists(path) ? path : std::string();
}

struct BpsInputs {
  Tensor basis;   // (1024, 3)
  Tensor points;  // (4096, 3) normalised samples
};

std::shared_ptr<BpsInputs> bps_inputs() {
  auto in = std::make_shared<BpsInputs>();
  Rng rng(42);
  const std::string basis_path = shared_file("stacom_test01/bps_basis_seed42.npy");
  in->basis = basis_path.empty() ? generate_bps_basis(1024, rng) : load_bps_basis(basis_path);
  const std::string mesh_path = shared_file("stacom_test01/box001.obj");
  if (!mesh_path.empty()) {
    in->points = normalise_points(sample_surface(load_mesh(mesh_path).mesh, 4096, rng).points).points;
  } else {
    in->points = Tensor({4096, 3});  // points on the unit sphere
    for (int64_t i = 0; i < 4096; ++i) {
      const Vec3 d{rng.normal(), rng.normal(), rng.normal()};
      for (int k = 0; k < 3; ++k) in->points.at(i, k) = float(d[k] / norm(d));
    }
  }
  return in;
}

Case bps_case(const std::string& name, BpsKernel kernel, const char* kernel_name) {
  Case c;
  c.name = name;
  c.description = std::string("BPS distances, 1024 basis points × 4096 samples, brute force, ") + kernel_name;
  c.flops = 8.0 * 1024 * 4096;  // per pair: 3 subtractions, 1 multiply, 2 FMAs
  c.setup = [kernel](const Context&) {
    auto in = bps_inputs();
    auto out = std::make_shared<Tensor>();
    return Work([in, out, kernel] {
      *out = bps_distances(in->basis, in->points, kernel);
      do_not_optimise(out->data());
    });
  };
  c.kernel = [kernel_name] { return std::string("bps_nearest_") + kernel_name; };
  return c;
}

struct DistanceInputs {
  std::unique_ptr<MeshDistance> distance;
  std::vector<float> queries;  // (10000, 3)
  std::vector<float> out;      // (10000,)
};

std::shared_ptr<DistanceInputs> distance_inputs(const std::string& mesh_path) {
  auto in = std::make_shared<DistanceInputs>();
  const TriMesh mesh = load_mesh(mesh_path).mesh;
  in->distance = std::make_unique<MeshDistance>(mesh);
  const Aabb box = bounding_box(mesh.vertices);
  const Vec3 centre = (box.lo + box.hi) * 0.5, half = box.extent() * 0.6;
  Rng rng(7);
  in->queries.resize(10000 * 3);
  for (int64_t i = 0; i < 10000; ++i)
    for (int k = 0; k < 3; ++k) in->queries[i * 3 + k] = float(centre[k] + rng.uniform(-1, 1) * half[k]);
  in->out.resize(10000);
  return in;
}

}  // namespace

STACOM_BENCH_CASES(geometry) {
  std::vector<Case> cases;
  cases.push_back(bps_case("bps_1024x4096", BpsKernel::Auto, "auto"));
  if (bps_kernel_available(BpsKernel::Avx2)) cases.push_back(bps_case("bps_1024x4096_avx2", BpsKernel::Avx2, "avx2"));
  cases.push_back(bps_case("bps_1024x4096_ref", BpsKernel::Reference, "ref"));

  const std::string mesh_path = shared_file("stacom_test01/box001.obj");
  if (mesh_path.empty()) return cases;  // the distance cases need the real mesh
  for (const bool is_signed : {true, false}) {
    Case c;
    c.name = is_signed ? "sdf_box001_10k" : "udf_box001_10k";
    c.description = is_signed ? "signed distance of 10,000 points to box001 (BVH + fast winding number, beta 2)"
                              : "unsigned distance of 10,000 points to box001 (BVH)";
    c.setup = [mesh_path, is_signed](const Context&) {
      auto in = distance_inputs(mesh_path);
      return Work([in, is_signed] {
        if (is_signed)
          in->distance->signed_distances(in->queries.data(), 10000, in->out.data());
        else
          in->distance->unsigned_distances(in->queries.data(), 10000, in->out.data());
        do_not_optimise(in->out.data());
      });
    };
    cases.push_back(c);
  }
  return cases;
}
