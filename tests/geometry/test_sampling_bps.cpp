// tests/geometry/test_sampling_bps.cpp — the seeded generator, area-weighted surface sampling,
// farthest-point sampling, and BPS (basis, normalisation, every nearest-point kernel against the
// naive reference, the shared release basis).
#include <doctest/doctest.h>
#include <omp.h>

#include <algorithm>
#include <cmath>
#include <set>

#include "engine/geometry/bps.h"
#include "engine/geometry/mesh_distance.h"
#include "engine/geometry/sampling.h"
#include "engine/random.h"
#include "tests/test_support.h"
#include "weights_format/npy.h"

using namespace stacom;
using namespace stacom::geometry;

namespace {

// Four separate right triangles in the z = 0 plane with areas 1, 2, 3, 4 (legs √(2a), √(2a)).
TriMesh four_triangles() {
  TriMesh m;
  for (int f = 0; f < 4; ++f) {
    const double leg = std::sqrt(2.0 * (f + 1));
    const Vec3 origin{10.0 * f, 0, 0};
    const int32_t base = int32_t(m.vertices.size());
    m.vertices.push_back(origin);
    m.vertices.push_back(origin + Vec3{leg, 0, 0});
    m.vertices.push_back(origin + Vec3{0, leg, 0});
    m.faces.push_back({base, base + 1, base + 2});
  }
  return m;
}

}  // namespace

TEST_CASE("rng: seeded, streams independent, uniform and normal moments") {
  Rng a(42), b(42), c(43), d(42, 1);
  bool all_equal = true, differs_seed = false, differs_stream = false;
  for (int i = 0; i < 100; ++i) {
    const uint64_t x = a.next_u64();
    all_equal = all_equal && x == b.next_u64();
    differs_seed = differs_seed || x != c.next_u64();
    differs_stream = differs_stream || x != d.next_u64();
  }
  CHECK(all_equal);
  CHECK(differs_seed);
  CHECK(differs_stream);

  Rng r(7);
  const int n = 200000;
  double sum = 0, sum2 = 0, nsum = 0, nsum2 = 0;
  int counts[10] = {};
  for (int i = 0; i < n; ++i) {
    const double u = r.uniform();
    CHECK_UNARY(u >= 0.0);
    CHECK_UNARY(u < 1.0);
    sum += u, sum2 += u * u;
    const double z = r.normal();
    nsum += z, nsum2 += z * z;
    counts[r.below(10)]++;
  }
  // Means within 5 standard errors: σ(u) = 1/√12, σ(z) = 1; var(z²) = 2.
  CHECK(std::fabs(sum / n - 0.5) < 5 * std::sqrt(1.0 / 12 / n));
  CHECK(std::fabs(sum2 / n - 1.0 / 3.0) < 5 * std::sqrt((1.0 / 5 - 1.0 / 9) / n));
  CHECK(std::fabs(nsum / n) < 5 / std::sqrt(double(n)));
  CHECK(std::fabs(nsum2 / n - 1.0) < 5 * std::sqrt(2.0 / n));
  // below(10): chi-square with 9 degrees of freedom under 27.88 (p = 0.001).
  double chi2 = 0;
  for (int k = 0; k < 10; ++k) chi2 += (counts[k] - n / 10.0) * (counts[k] - n / 10.0) / (n / 10.0);
  CHECK(chi2 < 27.88);
  for (int i = 0; i < 1000; ++i) {
    const float f = r.uniform_f32();
    CHECK_UNARY(f >= 0.f);
    CHECK_UNARY(f < 1.f);
  }
}

TEST_CASE("sampling: face frequencies proportional to area, points uniform on their face, face normals") {
  const TriMesh mesh = four_triangles();
  Rng rng(2024);
  const int64_t n = 100000;
  const SurfaceSamples s = sample_surface(mesh, n, rng);
  REQUIRE(s.points.dim(0) == n);
  int64_t counts[4] = {};
  Vec3 sums[4];
  for (int64_t i = 0; i < n; ++i) {
    const int f = s.faces[i];
    REQUIRE(f >= 0);
    REQUIRE(f < 4);
    counts[f]++;
    const Vec3 p{s.points.at(i, 0), s.points.at(i, 1), s.points.at(i, 2)};
    sums[f] += p;
    // On its triangle: z = 0, and inside the legs' right triangle (x', y' ≥ 0, x' + y' ≤ leg).
    const double leg = std::sqrt(2.0 * (f + 1));
    const double x = p.x - 10.0 * f, y = p.y;
    CHECK_UNARY(p.z == 0.0);
    CHECK_UNARY(x >= -1e-6);
    CHECK_UNARY(y >= -1e-6);
    CHECK_UNARY(x + y <= leg + 1e-5);
    CHECK_UNARY(s.normals.at(i, 2) == 1.f);
  }
  // Chi-square against areas 1:2:3:4, 3 degrees of freedom: under 16.27 (p = 0.001).
  double chi2 = 0;
  for (int f = 0; f < 4; ++f) {
    const double expected = n * (f + 1) / 10.0;
    chi2 += (counts[f] - expected) * (counts[f] - expected) / expected;
  }
  CHECK(chi2 < 16.27);
  // Uniform on each triangle: the sample mean is the centroid (leg/3, leg/3) within 5 standard errors
  // (the coordinate variance over a right triangle with legs L is L²/18).
  for (int f = 0; f < 4; ++f) {
    const double leg = std::sqrt(2.0 * (f + 1));
    const double se = std::sqrt(leg * leg / 18.0 / double(counts[f]));
    CHECK(std::fabs(sums[f].x / counts[f] - (10.0 * f + leg / 3)) < 5 * se);
    CHECK(std::fabs(sums[f].y / counts[f] - leg / 3) < 5 * se);
  }
  // Seeded: the same seed gives the same bits, another seed other points.
  Rng again(2024), other(2025);
  const SurfaceSamples s2 = sample_surface(mesh, n, again), s3 = sample_surface(mesh, n, other);
  CHECK(std::equal(s.points.data(), s.points.data() + 3 * n, s2.points.data()));
  CHECK(!std::equal(s.points.data(), s.points.data() + 3 * n, s3.points.data()));
  CHECK_THROWS_AS(sample_surface(mesh, 0, rng), std::invalid_argument);
}

TEST_CASE("sampling: samples on box001 lie on its surface with unit face normals") {
  const auto path = test::shared_data("stacom_test01/box001.obj");
  if (!path) return;
  const TriMesh mesh = load_mesh(*path).mesh;
  Rng rng(42);
  const SurfaceSamples s = sample_surface(mesh, 4096, rng);
  const MeshDistance distance(mesh);
  double worst = 0, worst_normal = 0;
  for (int64_t i = 0; i < 4096; ++i) {
    worst = std::max(worst, distance.unsigned_distance({s.points.at(i, 0), s.points.at(i, 1), s.points.at(i, 2)}));
    const Vec3 n{s.normals.at(i, 0), s.normals.at(i, 1), s.normals.at(i, 2)};
    worst_normal = std::max(worst_normal, std::fabs(norm(n) - 1.0));
    const Vec3 expected = face_normal(mesh, s.faces[i]);
    CHECK(dot(n, expected) > 1 - 1e-6);
  }
  CHECK(worst < 1e-7);  // float32 rounding of coordinates below 0.41 m
  CHECK(worst_normal < 1e-6);
}

TEST_CASE("fps: greedy max-min property, distinct indices, cube corners first") {
  const Tensor points = test::random_tensor({500, 3}, 11);
  const int64_t k = 40;
  const std::vector<int64_t> chosen = farthest_point_sampling(points, k, 3);
  REQUIRE(int64_t(chosen.size()) == k);
  CHECK(chosen[0] == 3);
  CHECK(std::set<int64_t>(chosen.begin(), chosen.end()).size() == size_t(k));
  auto d2 = [&](int64_t i, int64_t j) {
    double s = 0;
    for (int c = 0; c < 3; ++c)
      s += (double(points.at(i, c)) - points.at(j, c)) * (double(points.at(i, c)) - points.at(j, c));
    return s;
  };
  // Each choice maximises the distance to the points chosen before it (checked by brute force).
  for (int64_t step = 1; step < k; ++step) {
    auto to_set = [&](int64_t i) {
      double best = INFINITY;
      for (int64_t s = 0; s < step; ++s) best = std::min(best, d2(i, chosen[s]));
      return best;
    };
    double farthest = 0;
    for (int64_t i = 0; i < 500; ++i) farthest = std::max(farthest, to_set(i));
    CHECK(to_set(chosen[step]) == farthest);
  }
  // The 8 corners of a cube come out before any of 200 points inside [0.25, 0.75]³.
  Tensor cube({208, 3});
  Rng rng(5);
  for (int i = 0; i < 208; ++i)
    for (int c = 0; c < 3; ++c) cube.at(i, c) = i < 8 ? float((i >> c) & 1) : float(rng.uniform(0.25, 0.75));
  const std::vector<int64_t> corners = farthest_point_sampling(cube, 8, 0);
  CHECK(std::set<int64_t>(corners.begin(), corners.end()) == std::set<int64_t>{0, 1, 2, 3, 4, 5, 6, 7});
  // Every point once when k = N, duplicates included.
  Tensor dup({5, 3});
  const std::vector<int64_t> all = farthest_point_sampling(dup, 5, 2);
  CHECK(std::set<int64_t>(all.begin(), all.end()).size() == 5);
  CHECK_THROWS_AS(farthest_point_sampling(points, 501), std::invalid_argument);
  CHECK_THROWS_AS(farthest_point_sampling(points, 5, 500), std::invalid_argument);
}

TEST_CASE("bps: every kernel equals the float reference bit for bit on odd sizes") {
  for (int64_t n : {1, 3, 4, 5, 13, 64}) {
    for (int64_t m : {1, 7, 8, 15, 16, 17, 37, 100}) {
      const Tensor basis = test::random_tensor({n, 3}, uint64_t(n * 1000 + m));
      const Tensor points = test::random_tensor({m, 3}, uint64_t(n * 7 + m * 13), -2.f, 2.f);
      std::vector<float> ref_d(n);
      std::vector<int32_t> ref_i(n);
      bps_nearest_ref<float>(basis.data(), n, points.data(), m, ref_d.data(), ref_i.data());
      for (BpsKernel kernel : {BpsKernel::Reference, BpsKernel::Avx2, BpsKernel::Avx512}) {
        if (!bps_kernel_available(kernel)) {
          MESSAGE("kernel " << int(kernel) << " not supported by this CPU: not tested");
          continue;
        }
        Tensor d, deltas;
        std::vector<int32_t> idx;
        bps_nearest(basis, points, kernel, &d, &deltas, &idx);
        CHECK(std::equal(ref_d.begin(), ref_d.end(), d.data()));
        CHECK(idx == ref_i);
        for (int64_t b = 0; b < n; ++b)
          for (int c = 0; c < 3; ++c) CHECK(deltas.at(b, c) == points.at(ref_i[b], c) - basis.at(b, c));
      }
    }
  }
  // Ties: duplicated points give the first index.
  Tensor basis({1, 3});
  Tensor twice({4, 3});
  for (int c = 0; c < 3; ++c) twice.at(1, c) = twice.at(3, c) = 0.f, twice.at(0, c) = twice.at(2, c) = 5.f;
  for (BpsKernel kernel : {BpsKernel::Reference, BpsKernel::Avx2, BpsKernel::Avx512}) {
    if (!bps_kernel_available(kernel)) continue;
    std::vector<int32_t> idx;
    bps_nearest(basis, twice, kernel, nullptr, nullptr, &idx);
    CHECK(idx[0] == 1);
  }
}

TEST_CASE("bps: the release basis on box001 against a double brute force; threads do not change bits") {
  const auto basis_path = test::shared_data("stacom_test01/bps_basis_seed42.npy");
  const auto mesh_path = test::shared_data("stacom_test01/box001.obj");
  if (!basis_path || !mesh_path) return;
  const Tensor basis = load_bps_basis(*basis_path);
  REQUIRE(basis.dim(0) == 1024);
  // docs/RELEASE_NETWORKS.md §5: basis[0] = (0.2086255, −0.7120282, 0.5137987).
  CHECK(basis.at(0, 0) == doctest::Approx(0.2086255).epsilon(1e-6));
  CHECK(basis.at(0, 1) == doctest::Approx(-0.7120282).epsilon(1e-6));
  CHECK(basis.at(0, 2) == doctest::Approx(0.5137987).epsilon(1e-6));

  Rng rng(42);
  const SurfaceSamples samples = sample_surface(load_mesh(*mesh_path).mesh, 4096, rng);
  const NormalisedPoints normalised = normalise_points(samples.points);
  // Normalised: mean 0, largest norm 1.
  Vec3 mean;
  double largest = 0;
  for (int64_t i = 0; i < 4096; ++i) {
    const Vec3 p{normalised.points.at(i, 0), normalised.points.at(i, 1), normalised.points.at(i, 2)};
    mean += p * (1.0 / 4096);
    largest = std::max(largest, norm(p));
  }
  CHECK(norm(mean) < 1e-6);
  CHECK(largest == doctest::Approx(1.0).epsilon(1e-6));
  CHECK(normalised.scale == doctest::Approx(0.5 * std::sqrt(0.50 * 0.50 + 0.63 * 0.63 + 0.81 * 0.81)).epsilon(0.05));

  std::vector<double> basis64(basis.data(), basis.data() + 1024 * 3);
  std::vector<double> points64(normalised.points.data(), normalised.points.data() + 4096 * 3);
  std::vector<double> ref_d(1024);
  std::vector<int32_t> ref_i(1024);
  bps_nearest_ref<double>(basis64.data(), 1024, points64.data(), 4096, ref_d.data(), ref_i.data());

  omp_set_num_threads(1);
  const Tensor one_thread = bps_distances(basis, normalised.points);
  omp_set_num_threads(2);
  Tensor two_threads, deltas;
  std::vector<int32_t> nearest;
  bps_nearest(basis, normalised.points, BpsKernel::Auto, &two_threads, &deltas, &nearest);
  CHECK(std::equal(one_thread.data(), one_thread.data() + 1024, two_threads.data()));
  // float32 against double: squared distances (values ≤ 4) agree to a few float32 ulps.
  double worst_d2 = 0;
  int index_mismatch = 0;
  for (int b = 0; b < 1024; ++b) {
    worst_d2 = std::max(worst_d2, std::fabs(double(two_threads.at(b)) * two_threads.at(b) - ref_d[b] * ref_d[b]));
    index_mismatch += nearest[b] != ref_i[b];
    // deltas: the vector to the nearest point, of length the distance.
    const double length = norm(Vec3{deltas.at(b, 0), deltas.at(b, 1), deltas.at(b, 2)});
    CHECK(length == doctest::Approx(two_threads.at(b)).epsilon(1e-5));
  }
  CHECK(worst_d2 < 1e-6);
  CHECK(index_mismatch <= 2);  // only exact near-ties may pick another sample
  CHECK(bps_deltas(basis, normalised.points).at(5, 1) == deltas.at(5, 1));
  // object_bps: the same composition from the same generator state.
  Rng same(42);
  const Tensor composed = object_bps(load_mesh(*mesh_path).mesh, basis, same);
  CHECK(std::equal(composed.data(), composed.data() + 1024, two_threads.data()));
}

TEST_CASE("bps: generated basis is uniform in the unit ball; normalisation of a single point") {
  Rng rng(9);
  const int64_t n = 100000;
  const Tensor basis = generate_bps_basis(n, rng);
  int64_t inner = 0;
  Vec3 mean;
  for (int64_t i = 0; i < n; ++i) {
    const Vec3 p{basis.at(i, 0), basis.at(i, 1), basis.at(i, 2)};
    const double r = norm(p);
    CHECK_UNARY(r <= 1.0 + 1e-6);
    inner += r < 0.5;
    mean += p * (1.0 / n);
  }
  // P(r < 0.5) = 1/8 for a uniform ball; 5 binomial standard errors.
  CHECK(std::fabs(double(inner) / n - 0.125) < 5 * std::sqrt(0.125 * 0.875 / n));
  CHECK(norm(mean) < 5 * std::sqrt(0.2 / n) * std::sqrt(3.0));  // var of a coordinate = 1/5
  Rng again(9);
  const Tensor same = generate_bps_basis(n, again);
  CHECK(std::equal(basis.data(), basis.data() + 3 * n, same.data()));

  Tensor single({3, 3});
  for (int i = 0; i < 3; ++i) single.at(i, 0) = 2.f, single.at(i, 1) = 3.f, single.at(i, 2) = 4.f;
  const NormalisedPoints np = normalise_points(single);
  CHECK(np.scale == 1.0);  // max norm below 1e-6 → 1
  CHECK(np.points.at(1, 2) == 0.f);
  CHECK(np.centre.z == doctest::Approx(4.0));
}

TEST_CASE("bps: basis file errors") {
  const std::string dir = test::temp_dir("bps_basis");
  auto write = [&](const std::string& name, const wf::NpyArray& a) {
    const std::string path = dir + "/" + name;
    wf::write_npy(path, a);
    return path;
  };
  auto error_of = [](const std::string& path) {
    try {
      load_bps_basis(path);
    } catch (const wf::FormatError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  const float ok[6] = {0.1f, 0.2f, 0.3f, -0.5f, 0.5f, 0.5f};
  CHECK(load_bps_basis(write("ok.npy", wf::NpyArray::from_float32(ok, {2, 3}))).at(1, 0) == -0.5f);
  CHECK(error_of(write("shape.npy", wf::NpyArray::from_float32(ok, {3, 2}))).find("shape: expected (N, 3)") !=
        std::string::npos);
  const float outside[3] = {0.9f, 0.9f, 0.f};
  CHECK(error_of(write("outside.npy", wf::NpyArray::from_float32(outside, {1, 3}))).find("exceeds 1") !=
        std::string::npos);
  const float nan[3] = {NAN, 0.f, 0.f};
  CHECK(error_of(write("nan.npy", wf::NpyArray::from_float32(nan, {1, 3}))).find("basis[0]: non-finite") !=
        std::string::npos);
  const int64_t ints[3] = {0, 0, 0};
  CHECK(error_of(write("int.npy", wf::NpyArray::from_int64(ints, {1, 3}))).find("dtype: expected float32 or float64") !=
        std::string::npos);
}
