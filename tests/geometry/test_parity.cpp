// tests/geometry/test_parity.cpp — geometry against PyTorch (tools/reference/fixtures_geometry.py):
// the release's BPS recipe with torch.mean / torch.linalg.norm / torch.cdist, and nearest rotations
// from torch.linalg.svd.
#include <doctest/doctest.h>

#include <cmath>

#include "engine/geometry/bps.h"
#include "engine/geometry/trajectory.h"
#include "tests/test_support.h"
#include "weights_format/npy.h"

using namespace stacom;
using namespace stacom::geometry;

TEST_CASE("parity: normalisation and BPS features against torch.cdist") {
  const wf::NpzReader fixture(test::fixture_path("geometry/bps_torch.npz"));
  const Tensor basis = fixture.read("basis").to_tensor();    // (256, 3)
  const Tensor points = fixture.read("points").to_tensor();  // (1000, 3)
  const Tensor expected_normalised = fixture.read("normalised").to_tensor();
  const Tensor expected_distances = fixture.read("distances").to_tensor();  // (256,)
  const std::vector<int64_t> expected_nearest = fixture.read("nearest").to_int64();
  const Tensor expected_deltas = fixture.read("deltas").to_tensor();  // (256, 3)

  const NormalisedPoints normalised = normalise_points(points);
  // Both compute in double and round once: equal up to one float32 rounding step (values ≤ 1).
  const test::DiffReport n = test::compare(normalised.points, expected_normalised);
  INFO(n.str());
  CHECK(n.max_abs_diff <= 1.2e-7);

  Tensor distances, deltas;
  std::vector<int32_t> nearest;
  bps_nearest(basis, normalised.points, BpsKernel::Auto, &distances, &deltas, &nearest);
  // torch's answer is in double from the float32 inputs; ours is float32 throughout: the squared
  // distances (≤ 4) agree to a few ulps, i.e. 1e-6 absolute.
  double worst_d2 = 0;
  int index_mismatch = 0;
  for (int64_t b = 0; b < 256; ++b) {
    const double ours = distances.at(b), theirs = expected_distances.at(b);
    worst_d2 = std::max(worst_d2, std::fabs(ours * ours - theirs * theirs));
    index_mismatch += nearest[b] != expected_nearest[b];
  }
  CHECK(worst_d2 < 1e-6);
  CHECK(index_mismatch == 0);
  const test::DiffReport d = test::compare(deltas, expected_deltas);
  INFO(d.str());
  CHECK(d.max_abs_diff <= 2.5e-7);
}

TEST_CASE("parity: re-orthonormalised rotations equal torch.linalg.svd's U·Vᵀ") {
  const wf::NpzReader fixture(test::fixture_path("geometry/orthonormalise.npz"));
  const std::vector<double> poses = fixture.read("poses").to_float64();          // (12, 4, 4)
  const std::vector<double> rotations = fixture.read("rotations").to_float64();  // (12, 3, 3)
  const Trajectory t = validate_trajectory(poses.data(), 12, "orthonormalise.npz");
  REQUIRE(t.warnings.size() == 1);
  CHECK(t.warnings[0].find("12 of 12 frames") != std::string::npos);
  double worst = 0;
  for (int64_t f = 0; f < 12; ++f)
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j)
        worst = std::max(worst, std::fabs(double(t.poses.at(f, i, j)) - rotations[f * 9 + i * 3 + j]));
  CHECK(worst < 1e-7);  // float32 storage of the result
}
