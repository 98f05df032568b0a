// tests/models/test_contact_regressor.cpp — the contact-point regressor against the PyTorch
// reference's own modules (tools/reference/fixtures_release.py contact_case, seed 2, reduced and
// full size; parity within 1e-4·max|ref|), bad input shapes, 1 vs 2 threads bit for bit, loading errors naming
// the first mismatching tensor.
#include <doctest/doctest.h>
#include <omp.h>

#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include "engine/models/contact_regressor.h"
#include "engine/models/test_models.h"
#include "tests/test_support.h"
#include "weights_format/manifest.h"
#include "weights_format/npy.h"

using namespace stacom;
using namespace stacom::models;

namespace {

constexpr uint64_t kContactSeed = 2;  // fixtures_release.py CONTACT_SEED

// Fixture entry as a Tensor, the leading batch axis of 1 dropped.
Tensor read_unbatched(const wf::NpzReader& z, const std::string& key) {
  const wf::NpyArray a = z.read(key);
  REQUIRE_MESSAGE((!a.shape.empty() && a.shape[0] == 1 && a.shape.size() <= 5), key << ": " << a.shape_str());
  const std::vector<float> v = a.to_float32();
  Shape s;
  s.nd = int(a.shape.size()) - 1;
  for (int i = 0; i < s.nd; ++i) s.d[i] = a.shape[size_t(i) + 1];
  Tensor t(s);
  std::memcpy(t.data(), v.data(), sizeof(float) * v.size());
  return t;
}

struct Inputs {
  Tensor obj_bps, obj_pose, obj_points;
};

// obj_points (T, N, 7) = [M·[p; 1] (world), local normal, affordance], as release_models.build_obj_points.
Inputs inputs() {
  const wf::NpzReader z(test::fixture_path("release/window_inputs.npz"));
  Inputs in;
  in.obj_bps = read_unbatched(z, "obj_bps");    // (1024)
  in.obj_pose = read_unbatched(z, "obj_pose");  // (T, 4, 4)
  const Tensor pts = z.read("surface_points").to_tensor(), nrm = z.read("surface_normals").to_tensor();
  const Tensor aff = z.read("affordance").to_tensor();
  const int64_t T = in.obj_pose.dim(0), N = pts.dim(0);
  in.obj_points = Tensor({T, N, 7});
  for (int64_t t = 0; t < T; ++t)
    for (int64_t n = 0; n < N; ++n) {
      float* row = &in.obj_points.at(t, n, 0);
      for (int r = 0; r < 3; ++r) {
        // torch.matmul in float32; the sum order may differ by an ulp, far inside the tolerance.
        float acc = 0.f;
        for (int k = 0; k < 3; ++k) acc += in.obj_pose.at(t, r, k) * pts.at(n, k);
        row[r] = acc + in.obj_pose.at(t, r, 3);
      }
      for (int k = 0; k < 3; ++k) row[3 + k] = nrm.at(n, k);
      row[6] = aff.at(n);
    }
  return in;
}

void check_close(const Tensor& got, const Tensor& ref, double tol, const std::string& what) {
  REQUIRE_MESSAGE(got.shape() == ref.shape(), what << ": " << got.shape().str() << " vs " << ref.shape().str());
  const test::DiffReport rep = test::compare(got, ref);
  MESSAGE(what << ": " << rep.str());
  CHECK_MESSAGE(rep.max_abs_diff <= tol * rep.max_abs_ref, what << ": " << rep.str());
}

void parity(const ContactConfig& cfg, const char* fixture) {
  const Inputs in = inputs();
  const wf::NpzReader ref(test::fixture_path(fixture));
  const ContactRegressor net = make_test_contact(cfg, kContactSeed);
  const auto out = net.forward(in.obj_bps, in.obj_pose, in.obj_points);
  check_close(out.points, read_unbatched(ref, "points"), 1e-4, std::string(fixture) + " points");
  check_close(out.logits, read_unbatched(ref, "logits"), 1e-4, std::string(fixture) + " logits");
}

}  // namespace

TEST_CASE("contact regressor: reduced size vs PyTorch") {
  parity(ContactConfig::reduced(), "release/contact_reduced.npz");
}

TEST_CASE("contact regressor: full size vs PyTorch") { parity(ContactConfig::full(), "release/contact_full.npz"); }

TEST_CASE("contact regressor: 1 vs 2 threads bit for bit; bad shapes rejected") {
  const Inputs in = inputs();
  const ContactRegressor net = make_test_contact(ContactConfig::reduced(), kContactSeed);
  const int saved = omp_get_max_threads();
  omp_set_num_threads(1);
  const auto a = net.forward(in.obj_bps, in.obj_pose, in.obj_points);
  omp_set_num_threads(2);
  const auto b = net.forward(in.obj_bps, in.obj_pose, in.obj_points);
  omp_set_num_threads(saved);
  CHECK(std::memcmp(a.points.data(), b.points.data(), sizeof(float) * size_t(a.points.numel())) == 0);
  CHECK(std::memcmp(a.logits.data(), b.logits.data(), sizeof(float) * size_t(a.logits.numel())) == 0);
  CHECK_THROWS_AS((void)net.forward(Tensor({5}), in.obj_pose, in.obj_points), std::invalid_argument);
  CHECK_THROWS_AS((void)net.forward(in.obj_bps, Tensor({3, 4, 4}), in.obj_points), std::invalid_argument);
  CHECK_THROWS_AS((void)net.forward(in.obj_bps, in.obj_pose, Tensor({128, 10, 6})), std::invalid_argument);
}

TEST_CASE("contact regressor: loading validates architecture, names and shapes, naming the first mismatch") {
  const ContactConfig cfg = ContactConfig::reduced();
  const ContactRegressor net = make_test_contact(cfg, kContactSeed);
  wf::Manifest m;
  m.architecture = kContactArchitecture;
  m.config = {{"hidden_dim", cfg.hidden_dim}, {"num_heads", cfg.num_heads},           {"num_layers", cfg.num_layers},
              {"ff_size", cfg.ff_size},       {"point_feat_dim", cfg.point_feat_dim}, {"bps_dim", cfg.bps_dim}};
  wf::NamedArrays arrays;
  for (const auto& s : contact_tensor_specs(cfg))
    arrays.push_back({s.name, wf::NpyArray::from_tensor(net.param(s.name))});
  const std::string dir = test::temp_dir("models_contact_load");
  wf::write_weights(dir + "/good.npz", m, arrays, true);
  const ContactRegressor loaded = ContactRegressor::load(dir + "/good.npz");
  CHECK(loaded.config().hidden_dim == cfg.hidden_dim);
  CHECK(loaded.config().num_layers == cfg.num_layers);
  for (const auto& s : contact_tensor_specs(cfg)) {
    REQUIRE(loaded.param(s.name).shape() == net.param(s.name).shape());
    CHECK(std::memcmp(loaded.param(s.name).data(), net.param(s.name).data(),
                      sizeof(float) * size_t(net.param(s.name).numel())) == 0);
  }
  // The error text of loading `path`, or "" when it loads.
  auto error_of = [](const std::string& path) -> std::string {
    try {
      (void)ContactRegressor::load(path);
    } catch (const wf::FormatError& e) {
      return e.what();
    }
    return "";
  };

  SUBCASE("missing tensor") {
    wf::NamedArrays missing;
    for (const auto& [name, array] : arrays)
      if (name != "temporal_encoder.layers.1.norm2.bias") missing.push_back({name, array});
    wf::write_weights(dir + "/missing.npz", m, missing, true);
    const std::string what = error_of(dir + "/missing.npz");
    MESSAGE(what);
    CHECK(what.find("temporal_encoder.layers.1.norm2.bias") != std::string::npos);
  }
  SUBCASE("wrong shape") {
    wf::NamedArrays wrong = arrays;
    for (auto& [name, array] : wrong)
      if (name == "point_mlp.2.weight" || name == "valid_head.weight")
        array = wf::NpyArray::from_tensor(Tensor({2, 2}));
    wf::write_weights(dir + "/wrong.npz", m, wrong, true);
    const std::string what = error_of(dir + "/wrong.npz");
    MESSAGE(what);
    CHECK(what.find("point_mlp.2.weight") != std::string::npos);
    CHECK(what.find("valid_head") == std::string::npos);  // only the first mismatch
  }
  SUBCASE("a configuration that does not fit the tensors") {
    wf::Manifest other = m;
    other.config["ff_size"] = 2 * cfg.ff_size;
    wf::write_weights(dir + "/config.npz", other, arrays, true);
    const std::string what = error_of(dir + "/config.npz");
    MESSAGE(what);
    CHECK(what.find("temporal_encoder.layers.0.linear1.weight") != std::string::npos);
  }
  SUBCASE("wrong architecture") {
    wf::Manifest other = m;
    other.architecture = "stacom-release-velocity";
    wf::write_weights(dir + "/arch.npz", other, arrays, true);
    const std::string what = error_of(dir + "/arch.npz");
    MESSAGE(what);
    CHECK(what.find("architecture") != std::string::npos);
    CHECK(what.find(kContactArchitecture) != std::string::npos);
  }
}
