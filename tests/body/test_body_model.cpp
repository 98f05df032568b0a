// tests/body/test_body_model.cpp — the SMPL-X format body model: loader errors, the synthetic model's
// properties, the optimised forward against the naive reference, FK/LBS gradients against central differences
// in double, the fused tape op, the joints-only path against the full path, 1 vs 2 threads bit for bit.
#include <doctest/doctest.h>
#include <omp.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <map>
#include <set>
#include <vector>

#include "engine/body/body_model.h"
#include "engine/body/lbs.h"
#include "engine/body/reference/body_model_ref.h"
#include "engine/body/rotations.h"
#include "engine/body/synthetic_body.h"
#include "tests/gradient_check.h"
#include "tests/test_support.h"

using namespace stacom;
using namespace stacom::body;

namespace {

// The synthetic arrays with seeded random pose correctives, so that the posedirs path is exercised too.
BodyModel model_with_posedirs() {
  SyntheticBody b = make_synthetic_body();
  wf::NpyArray& pd = b.arrays.at("posedirs");
  const int64_t n = pd.numel();
  const std::vector<double> r = test::random_doubles(static_cast<size_t>(n), 77, -0.01, 0.01);
  std::vector<float> v(r.begin(), r.end());
  pd = wf::NpyArray::from_float32(v.data(), pd.shape);
  return body_model_from_arrays(b.arrays, "synthetic+posedirs");
}

// Random local rotations (N, Jr, 9) from axis-angles of magnitude up to max_angle.
Tensor random_rotations(int64_t N, int Jr, uint64_t seed, float max_angle = 0.8f) {
  const Tensor aa = test::random_tensor({N, Jr, 3}, seed, -max_angle, max_angle);
  Tensor R({N, Jr, 9});
  for (int64_t i = 0; i < N * Jr; ++i) axis_angle_to_matrix(aa.data() + i * 3, R.data() + i * 9);
  return R;
}

std::string error_of(const std::map<std::string, wf::NpyArray>& arrays) {
  try {
    body_model_from_arrays(arrays, "model.npz");
  } catch (const wf::FormatError& e) {
    return e.what();
  }
  return "";
}

bool contains(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

}  // namespace

TEST_CASE("body loader: missing keys, inconsistent sizes and bad trees give clear errors") {
  const SyntheticBody b = make_synthetic_body();
  for (const char* key : {"v_template", "f", "J_regressor", "kintree_table", "weights", "posedirs", "shapedirs"}) {
    auto a = b.arrays;
    a.erase(key);
    const std::string e = error_of(a);
    CHECK_MESSAGE(contains(e, std::string("model.npz: ") + key + ": missing key"), e);
  }
  const int64_t V = b.arrays.at("v_template").shape[0];
  {  // weights with one vertex too few
    auto a = b.arrays;
    std::vector<float> w(static_cast<size_t>((V - 1) * 55), 0.0f);
    a["weights"] = wf::NpyArray::from_float32(w.data(), {V - 1, 55});
    const std::string e = error_of(a);
    CHECK_MESSAGE(contains(e, "weights: expected shape (V, J)"), e);
  }
  {  // J_regressor for 54 joints
    auto a = b.arrays;
    std::vector<float> w(static_cast<size_t>(54 * V), 0.0f);
    a["J_regressor"] = wf::NpyArray::from_float32(w.data(), {54, V});
    CHECK(contains(error_of(a), "J_regressor: expected shape"));
  }
  {  // posedirs with the wrong feature count
    auto a = b.arrays;
    std::vector<float> w(static_cast<size_t>(V * 3 * 10), 0.0f);
    a["posedirs"] = wf::NpyArray::from_float32(w.data(), {V, 3, 10});
    CHECK(contains(error_of(a), "posedirs: expected shape"));
  }
  {  // a face index beyond the vertices
    auto a = b.arrays;
    std::vector<int64_t> f = {0, 1, V};
    a["f"] = wf::NpyArray::from_int64(f.data(), {1, 3});
    CHECK(contains(error_of(a), "f: face index"));
  }
  {  // parents that are not a tree listed parents first: a forward reference and a self loop
    for (int64_t bad : {7, 5}) {
      auto a = b.arrays;
      std::vector<int64_t> k = a.at("kintree_table").to_int64();
      k[5] = bad;
      a["kintree_table"] = wf::NpyArray::from_int64(k.data(), {2, 55});
      const std::string e = error_of(a);
      CHECK_MESSAGE(contains(e, "kintree_table: joint 5 has parent " + std::to_string(bad)), e);
    }
  }
  {  // non-finite template
    auto a = b.arrays;
    std::vector<float> v = a.at("v_template").to_float32();
    v[10] = NAN;
    a["v_template"] = wf::NpyArray::from_float32(v.data(), {V, 3});
    CHECK(contains(error_of(a), "v_template: non-finite"));
  }
  {  // through a file: the error names the file
    const std::string dir = test::temp_dir("body_loader");
    auto a = b.arrays;
    a.erase("shapedirs");
    const std::string path = dir + "/broken.npz";
    wf::write_npz(path, a);
    try {
      load_body_model(path);
      FAIL("expected an error");
    } catch (const wf::FormatError& e) {
      CHECK(contains(e.what(), "broken.npz: shapedirs: missing key"));
    }
  }
}

TEST_CASE("synthetic body: SMPL-X tree, 1.70 m, closed surface, consistent regressors") {
  const BodyModel& m = default_body_model();
  CHECK(m.num_joints == 55);
  for (int j = 0; j < 55; ++j) CHECK(m.parents[j] == kSmplxParents[j]);
  CHECK(std::string(kSmplxJointNames[20]) == "left_wrist");
  CHECK(m.parents[20] == 18);  // left_wrist ← left_elbow
  CHECK(m.parents[37] == 20);  // left_thumb1 ← left_wrist
  CHECK(m.num_vertices > 2000);
  CHECK(m.num_vertices < 10000);
  CHECK(m.num_betas == 10);
  CHECK(m.shape_coeffs_in_file == 10);
  CHECK(m.expression_coeffs_in_file == 10);
  // Height.
  double ymin = 1e9, ymax = -1e9;
  for (int v = 0; v < m.num_vertices; ++v) {
    ymin = std::min(ymin, double(m.v_template[v * 3 + 1]));
    ymax = std::max(ymax, double(m.v_template[v * 3 + 1]));
  }
  CHECK(ymax - ymin == doctest::Approx(1.70).epsilon(0.01));
  // Closed and consistently oriented: every directed edge appears once and its reverse once.
  std::map<std::pair<int, int>, int> directed;
  for (int64_t f = 0; f < m.num_faces(); ++f)
    for (int k = 0; k < 3; ++k) ++directed[{m.faces[f * 3 + k], m.faces[f * 3 + (k + 1) % 3]}];
  int64_t bad_edges = 0;
  for (const auto& [e, count] : directed)
    if (count != 1 || !directed.count({e.second, e.first})) ++bad_edges;
  CHECK(bad_edges == 0);
  // Outward orientation: positive volume of a plausible size (overlapping parts count twice, so above ~0.07 m³).
  double vol = 0;
  for (int64_t f = 0; f < m.num_faces(); ++f) {
    const float* a = &m.v_template[m.faces[f * 3] * 3];
    const float* b = &m.v_template[m.faces[f * 3 + 1] * 3];
    const float* c = &m.v_template[m.faces[f * 3 + 2] * 3];
    vol +=
        (a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0]) + a[2] * (b[0] * c[1] - b[1] * c[0])) /
        6.0;
  }
  CHECK(vol > 0.05);
  CHECK(vol < 0.15);
  // J_regressor rows are convex combinations that reproduce the designed joints (SMPL-X-like rest positions).
  for (int j = 0; j < 55; ++j) {
    double s = 0;
    for (int32_t e = m.j_regressor.row_begin[j]; e < m.j_regressor.row_begin[j + 1]; ++e) s += m.j_regressor.val[e];
    CHECK(s == doctest::Approx(1.0).epsilon(1e-6));
  }
  auto joint = [&](int j, int k) { return double(m.j_template[j * 3 + k]); };
  CHECK(joint(0, 1) == doctest::Approx(-0.35).epsilon(1e-5));   // pelvis height
  CHECK(joint(20, 0) == doctest::Approx(0.69).epsilon(1e-5));   // left wrist reach (T-pose, +X)
  CHECK(joint(21, 0) == doctest::Approx(-0.69).epsilon(1e-5));  // right wrist mirrored
  CHECK(joint(7, 1) == doctest::Approx(-1.22).epsilon(1e-5));   // ankle
  CHECK(joint(15, 1) == doctest::Approx(0.27).epsilon(1e-5));   // head
  for (int j = 0; j < 55; ++j) {                                // left/right symmetry of the regressed joints
    const std::string name = kSmplxJointNames[j];
    if (name.rfind("left_", 0) != 0) continue;
    int r = -1;
    for (int q = 0; q < 55; ++q)
      if (std::string(kSmplxJointNames[q]) == "right_" + name.substr(5)) r = q;
    REQUIRE(r >= 0);
    CHECK(std::fabs(joint(j, 0) + joint(r, 0)) < 1e-6);
    CHECK(std::fabs(joint(j, 1) - joint(r, 1)) < 1e-6);
  }
  // Skinning weights: non-negative rows summing to one.
  for (int v = 0; v < m.num_vertices; ++v) {
    double s = 0;
    for (int j = 0; j < 55; ++j) {
      CHECK_FALSE(m.weights[v * 55 + j] < 0);
      s += m.weights[v * 55 + j];
    }
    if (std::fabs(s - 1) > 1e-5) FAIL("weights row " << v << " sums to " << s);
  }
  // Halpe-26: rows sum to one; wrists/elbows/hips regress to the joints at rest.
  const KeypointPlan& halpe = default_halpe_plan();
  CHECK(halpe.num_keypoints() == 26);
  CHECK(halpe.vertices.size() < 400);
  const BodyOutputs rest = body_forward(m, random_rotations(1, 1, 1, 0.0f), Tensor(), Tensor(), {false, &halpe});
  const int pairs[][2] = {{9, 20}, {10, 21}, {7, 18}, {11, 1}, {15, 7}, {19, 0}};  // Halpe index, SMPL-X joint
  for (const auto& p : pairs)
    for (int k = 0; k < 3; ++k)
      CHECK(rest.keypoints.at(0, p[0], k) == doctest::Approx(rest.joints.at(0, p[1], k)).epsilon(1e-5));
  CHECK(rest.keypoints.at(0, 0, 2) > 0.08);                          // nose at the front of the face
  CHECK(rest.keypoints.at(0, 17, 1) > 0.37);                         // head top
  CHECK(rest.keypoints.at(0, 24, 2) < rest.keypoints.at(0, 20, 2));  // heel behind the big toe
}

TEST_CASE("synthetic body: shape directions change stature, limb lengths and girth plausibly") {
  const BodyModel& m = default_body_model();
  auto shaped = [&](int b, float value) {
    Tensor betas({1, 10});
    betas.at(0, b) = value;
    return body_forward(m, random_rotations(1, 1, 1, 0.0f), betas, Tensor(), {true, nullptr});
  };
  auto height = [&](const BodyOutputs& o) {
    double lo = 1e9, hi = -1e9;
    for (int v = 0; v < m.num_vertices; ++v)
      lo = std::min(lo, double(o.vertices.at(0, v, 1))), hi = std::max(hi, double(o.vertices.at(0, v, 1)));
    return hi - lo;
  };
  const BodyOutputs base = shaped(0, 0.0f);
  const double h0 = height(base);
  CHECK(height(shaped(0, 2.0f)) - h0 > 0.08);  // stature: +2 → taller by more than 8 cm
  CHECK(height(shaped(0, -2.0f)) - h0 < -0.08);
  const BodyOutputs legs = shaped(2, 1.0f);
  CHECK(height(legs) - h0 > 0.04);                                               // longer legs → taller
  CHECK(legs.joints.at(0, 7, 1) < base.joints.at(0, 7, 1) - 0.04);               // ankles lower
  CHECK(std::fabs(legs.joints.at(0, 16, 1) - base.joints.at(0, 16, 1)) < 1e-6);  // shoulders unchanged
  const BodyOutputs arms = shaped(3, 1.0f);
  CHECK(arms.joints.at(0, 20, 0) - base.joints.at(0, 20, 0) > 0.03);  // longer arms reach further
  const BodyOutputs girth = shaped(1, 1.0f);
  CHECK(std::fabs(height(girth) - h0) < 0.01);  // girth does not change stature
  double widest0 = 0, widest1 = 0;              // waist half-width at spine1 height
  for (int v = 0; v < m.num_vertices; ++v)
    if (std::fabs(m.v_template[v * 3 + 1] + 0.24f) < 0.01f && std::fabs(m.v_template[v * 3]) < 0.2f) {
      widest0 = std::max(widest0, double(base.vertices.at(0, v, 0)));
      widest1 = std::max(widest1, double(girth.vertices.at(0, v, 0)));
    }
  CHECK(widest1 > widest0 * 1.08);
  // Every shape direction moves the surface.
  for (int b = 0; b < 10; ++b) {
    const BodyOutputs o = shaped(b, 1.0f);
    CHECK(test::compare(o.vertices, base.vertices).max_abs_diff > 0.005);
  }
}

TEST_CASE("synthetic body: written as .npz, loaded back identically") {
  const std::string dir = test::temp_dir("body_npz");
  write_synthetic_body(dir + "/synthetic_smplx.npz", dir + "/halpe.npy");
  const BodyModel loaded = load_body_model(dir + "/synthetic_smplx.npz");
  const BodyModel& m = default_body_model();
  CHECK(loaded.num_vertices == m.num_vertices);
  CHECK(loaded.v_template == m.v_template);
  CHECK(loaded.weights == m.weights);
  CHECK(loaded.shapedirs == m.shapedirs);
  CHECK(loaded.faces == m.faces);
  CHECK(loaded.j_template == m.j_template);
  CHECK(loaded.posedirs_all_zero);
  const SparseRows halpe = load_keypoint_regressor(dir + "/halpe.npy", m.num_vertices);
  CHECK(halpe.val == default_halpe_plan().regressor.val);
  CHECK(halpe.col == default_halpe_plan().regressor.col);
  CHECK_THROWS_AS(load_keypoint_regressor(dir + "/halpe.npy", m.num_vertices + 1), wf::FormatError);
  // When asked (STACOM_WRITE_SYNTHETIC_BODY=DIR), leave a copy for tools/reference/fixtures_body.py.
  if (const char* out = std::getenv("STACOM_WRITE_SYNTHETIC_BODY")) {
    std::filesystem::create_directories(out);
    write_synthetic_body(std::string(out) + "/synthetic_smplx.npz", std::string(out) + "/synthetic_halpe.npy");
  }
}

TEST_CASE("release Halpe regressor: loads sparse with 153 non-zeros") {
  const auto path = test::shared_data("stacom_test01/J_regressor_halpe_smplx.npy");
  if (!path) return;
  const SparseRows r = load_keypoint_regressor(*path, 10475);
  CHECK(r.rows == 26);
  CHECK(r.nnz() == 153);
  // It belongs to the real 10,475-vertex mesh, not to the synthetic one.
  CHECK_THROWS_AS(make_keypoint_plan(default_body_model(), r), std::invalid_argument);
}

TEST_CASE("body forward: optimised path equals the naive reference") {
  const BodyModel m = model_with_posedirs();
  const int N = 3;
  const Tensor R = random_rotations(N, 55, 5);
  const Tensor betas = test::random_tensor({N, 10}, 6, -2, 2);
  const Tensor transl = test::random_tensor({N, 3}, 7);
  const BodyOutputs out = body_forward(m, R, betas, transl, {true, &default_halpe_plan()});
  for (int n = 0; n < N; ++n) {
    std::vector<double> Rd(55 * 9), bd(10), td(3), vd(m.num_vertices * 3), jd(55 * 3);
    for (int i = 0; i < 55 * 9; ++i) Rd[i] = R.data()[n * 55 * 9 + i];
    for (int i = 0; i < 10; ++i) bd[i] = betas.data()[n * 10 + i];
    for (int i = 0; i < 3; ++i) td[i] = transl.data()[n * 3 + i];
    lbs_reference<double>(m, Rd.data(), bd.data(), 10, td.data(), vd.data(), jd.data());
    std::vector<float> vo(out.vertices.data() + n * m.num_vertices * 3,
                          out.vertices.data() + (n + 1) * m.num_vertices * 3);
    std::vector<float> jo(out.joints.data() + n * 165, out.joints.data() + (n + 1) * 165);
    const test::DiffReport rv =
        test::compare(std::vector<double>(vo.begin(), vo.end()).data(), vd.data(), m.num_vertices * 3);
    const test::DiffReport rj = test::compare(std::vector<double>(jo.begin(), jo.end()).data(), jd.data(), 165);
    CHECK_MESSAGE(rv.relative() < 1e-5, rv.str());
    CHECK_MESSAGE(rj.relative() < 1e-5, rj.str());
  }
  // Default rotations: giving only the 22 body joints equals giving all 55 with identities for the rest.
  Tensor R22({N, 22, 9});
  for (int n = 0; n < N; ++n) std::memcpy(R22.data() + n * 22 * 9, R.data() + n * 55 * 9, sizeof(float) * 22 * 9);
  Tensor R55 = R.clone();
  for (int n = 0; n < N; ++n)
    for (int j = 22; j < 55; ++j)
      for (int i = 0; i < 9; ++i) R55.data()[(n * 55 + j) * 9 + i] = (i % 4 == 0) ? 1.0f : 0.0f;
  const BodyOutputs a = body_forward(m, R22, betas, transl, {true, nullptr});
  const BodyOutputs b = body_forward(m, R55, betas, transl, {true, nullptr});
  CHECK(std::memcmp(a.vertices.data(), b.vertices.data(), sizeof(float) * a.vertices.numel()) == 0);
  // Bad shapes are errors, not crashes.
  CHECK_THROWS_AS(body_forward(m, test::random_tensor({2, 56, 9}, 1), Tensor(), Tensor(), {}), std::invalid_argument);
  CHECK_THROWS_AS(body_forward(m, R, test::random_tensor({N, 11}, 1), Tensor(), {}), std::invalid_argument);
  CHECK_THROWS_AS(body_forward(m, R, betas, test::random_tensor({N, 2}, 1), {}), std::invalid_argument);
}

namespace {

// Scalar loss of one body in double: gj·joints + gk·keypoints + gv·(vertices of `verts`), all through the
// per-body kernels. x = [rotations (Jr·9), betas (10), transl (3)].
struct BodyLoss {
  const BodyModel& m;
  const KeypointPlan& plan;
  std::vector<int> verts;  // extra vertices with a loss term
  int Jr;
  std::vector<double> gj, gk, gv;

  double eval(const std::vector<double>& x) const {
    std::vector<double> state(lbs::pose_state_size(55));
    const auto s = lbs::pose_buffers(state.data(), 55);
    const double* betas = x.data() + Jr * 9;
    const double* tr = betas + 10;
    lbs::pose_forward<double>(m, x.data(), Jr, betas, 10, s);
    double L = 0;
    for (int i = 0; i < 165; ++i) L += gj[i] * (s.tg[i] + tr[i % 3]);
    double vp[3], out[3];
    for (int q = 0; q < plan.num_keypoints(); ++q) {
      double acc[3] = {0, 0, 0};
      for (int32_t e = plan.regressor.row_begin[q]; e < plan.regressor.row_begin[q + 1]; ++e) {
        lbs::skin_vertex<double>(m, plan.regressor.col[e], s, betas, 10, vp, out);
        for (int k = 0; k < 3; ++k) acc[k] += plan.regressor.val[e] * (out[k] + tr[k]);
      }
      for (int k = 0; k < 3; ++k) L += gk[q * 3 + k] * acc[k];
    }
    for (size_t i = 0; i < verts.size(); ++i) {
      lbs::skin_vertex<double>(m, verts[i], s, betas, 10, vp, out);
      for (int k = 0; k < 3; ++k) L += gv[i * 3 + k] * (out[k] + tr[k]);
    }
    return L;
  }

  std::vector<double> grad(const std::vector<double>& x) const {
    std::vector<double> state(lbs::pose_state_size(55));
    const auto s = lbs::pose_buffers(state.data(), 55);
    const double* betas = x.data() + Jr * 9;
    lbs::pose_forward<double>(m, x.data(), Jr, betas, 10, s);
    std::vector<double> g(x.size(), 0.0), dA(55 * 12, 0.0), dpf(m.num_pose_features, 0.0),
        scratch(lbs::pose_backward_scratch_size(55));
    double* dbet = g.data() + Jr * 9;
    double* dtr = dbet + 10;
    for (int i = 0; i < 165; ++i) dtr[i % 3] += gj[i];
    double vp[3], out[3];
    for (int q = 0; q < plan.num_keypoints(); ++q)
      for (int32_t e = plan.regressor.row_begin[q]; e < plan.regressor.row_begin[q + 1]; ++e) {
        double gv3[3];
        for (int k = 0; k < 3; ++k) gv3[k] = plan.regressor.val[e] * gk[q * 3 + k], dtr[k] += gv3[k];
        lbs::skin_vertex<double>(m, plan.regressor.col[e], s, betas, 10, vp, out);
        lbs::skin_vertex_backward<double>(m, plan.regressor.col[e], s, vp, gv3, dA.data(), dpf.data(), dbet, 10);
      }
    for (size_t i = 0; i < verts.size(); ++i) {
      lbs::skin_vertex<double>(m, verts[i], s, betas, 10, vp, out);
      for (int k = 0; k < 3; ++k) dtr[k] += gv[i * 3 + k];
      lbs::skin_vertex_backward<double>(m, verts[i], s, vp, &gv[i * 3], dA.data(), dpf.data(), dbet, 10);
    }
    lbs::pose_backward<double>(m, s, gj.data(), dA.data(), dpf.data(), g.data(), Jr, dbet, 10, scratch.data());
    return g;
  }
};

}  // namespace

TEST_CASE("FK/LBS backward against central differences (double)") {
  const BodyModel m = model_with_posedirs();
  for (int Jr : {22, 55}) {
    BodyLoss loss{m, default_halpe_plan(), {}, Jr, {}, {}, {}};
    for (int v = 0; v < m.num_vertices; v += 97) loss.verts.push_back(v);
    loss.gj = test::random_doubles(165, 1);
    loss.gk = test::random_doubles(78, 2);
    loss.gv = test::random_doubles(loss.verts.size() * 3, 3);
    std::vector<double> x(Jr * 9 + 13);
    const Tensor R = random_rotations(1, Jr, 4 + Jr);
    for (int i = 0; i < Jr * 9; ++i) x[i] = R.data()[i];
    const std::vector<double> b = test::random_doubles(13, 5, -1.5, 1.5);
    for (int i = 0; i < 13; ++i) x[Jr * 9 + i] = b[i];
    const std::vector<double> analytic = loss.grad(x);
    const std::vector<double> numeric = test::numeric_gradient(
        x, [&] { return loss.eval(x); }, 1e-6);
    const test::DiffReport r = test::compare(analytic.data(), numeric.data(), static_cast<int64_t>(x.size()));
    CHECK_MESSAGE(r.relative() < 1e-6, "Jr=" << Jr << " " << r.str());
    CHECK(r.max_abs_ref > 1e-2);  // the check is not vacuous
  }
}

namespace {

struct TapeRun {
  Tensor joints, keypoints, vertices, g6d, gbetas, gtransl;
};

// 6D pose (N, 22, 6) → matrices → body; loss = Σ dj·joints + Σ dk·keypoints (+ Σ dv·vertices when full).
TapeRun run_tape(const BodyModel& m, const KeypointPlan& plan, bool full, int threads) {
  omp_set_num_threads(threads);
  const int N = 6;
  const Tensor d6 = test::random_tensor({N, 22, 6}, 21);
  const Tensor betas = test::random_tensor({N, 10}, 22, -1, 1);
  const Tensor transl = test::random_tensor({N, 3}, 23);
  Tape tape;
  Var x = tape.input(d6, true), b = tape.input(betas, true), t = tape.input(transl, true);
  Var R = rot6d_to_matrix(tape, x);
  BodyVars out = body_forward(tape, m, R, b, t, {full, &plan});
  const Tensor dj = test::random_tensor({N, 55, 3}, 24), dk = test::random_tensor({N, 26, 3}, 25);
  // Sum the outputs' gradients through the tape: backward of each with its own dy, accumulated by hand.
  TapeRun r;
  r.joints = tape.value(out.joints).clone();
  r.keypoints = tape.value(out.keypoints).clone();
  if (full) r.vertices = tape.value(out.vertices).clone();
  // One backward pass: a tiny "sum of dot products" op combines both outputs into a scalar.
  Tensor loss_value({1});
  Var loss = tape.record(loss_value, {out.joints, out.keypoints}, [&, out](Tape& tp, const Tensor& dy) {
    Tensor* gj = tp.grad_for(out.joints);
    Tensor* gk = tp.grad_for(out.keypoints);
    for (int64_t i = 0; i < gj->numel(); ++i) gj->data()[i] += dy.data()[0] * dj.data()[i];
    for (int64_t i = 0; i < gk->numel(); ++i) gk->data()[i] += dy.data()[0] * dk.data()[i];
  });
  tape.backward(loss);
  r.g6d = tape.grad(x).clone();
  r.gbetas = tape.grad(b).clone();
  r.gtransl = tape.grad(t).clone();
  return r;
}

bool same_bits(const Tensor& a, const Tensor& b) {
  return a.numel() == b.numel() && std::memcmp(a.data(), b.data(), sizeof(float) * a.numel()) == 0;
}

}  // namespace

TEST_CASE("body tape op: joints-only path equals the full path; 1 vs 2 threads bit for bit; gradients vs double") {
  const BodyModel m = model_with_posedirs();
  const KeypointPlan& plan = default_halpe_plan();
  const TapeRun sub1 = run_tape(m, plan, false, 1);
  const TapeRun sub2 = run_tape(m, plan, false, 2);
  const TapeRun full1 = run_tape(m, plan, true, 1);
  const TapeRun full2 = run_tape(m, plan, true, 2);
  // Joints-only (subset skinning) and full skinning give the same keypoints and gradients, bit for bit.
  CHECK(same_bits(sub1.keypoints, full1.keypoints));
  CHECK(same_bits(sub1.joints, full1.joints));
  CHECK(same_bits(sub1.g6d, full1.g6d));
  CHECK(same_bits(sub1.gbetas, full1.gbetas));
  CHECK(same_bits(sub1.gtransl, full1.gtransl));
  // Thread count does not change a bit.
  CHECK(same_bits(sub1.keypoints, sub2.keypoints));
  CHECK(same_bits(sub1.g6d, sub2.g6d));
  CHECK(same_bits(sub1.gbetas, sub2.gbetas));
  CHECK(same_bits(full1.vertices, full2.vertices));
  CHECK(same_bits(full1.g6d, full2.g6d));
  // The float tape gradient against the double kernels (6D backward by the double template).
  const int N = 6;
  const Tensor d6 = test::random_tensor({N, 22, 6}, 21);
  const Tensor betas = test::random_tensor({N, 10}, 22, -1, 1);
  const Tensor transl = test::random_tensor({N, 3}, 23);
  const Tensor dj = test::random_tensor({N, 55, 3}, 24), dk = test::random_tensor({N, 26, 3}, 25);
  std::vector<double> g6_ref(static_cast<size_t>(N) * 22 * 6), gb_ref(N * 10), gt_ref(N * 3);
  for (int n = 0; n < N; ++n) {
    BodyLoss loss{m, plan, {}, 22, {}, {}, {}};
    loss.gj.assign(dj.data() + n * 165, dj.data() + (n + 1) * 165);
    loss.gk.assign(dk.data() + n * 78, dk.data() + (n + 1) * 78);
    std::vector<double> x(22 * 9 + 13);
    for (int j = 0; j < 22; ++j) {
      double in6[6];
      for (int i = 0; i < 6; ++i) in6[i] = d6.data()[(n * 22 + j) * 6 + i];
      rot6d_to_matrix(in6, &x[j * 9]);
    }
    for (int i = 0; i < 10; ++i) x[198 + i] = betas.data()[n * 10 + i];
    for (int i = 0; i < 3; ++i) x[208 + i] = transl.data()[n * 3 + i];
    const std::vector<double> g = loss.grad(x);
    for (int j = 0; j < 22; ++j) {
      double in6[6];
      for (int i = 0; i < 6; ++i) in6[i] = d6.data()[(n * 22 + j) * 6 + i];
      rot6d_to_matrix_backward(in6, &g[j * 9], &g6_ref[(n * 22 + j) * 6]);
    }
    for (int i = 0; i < 10; ++i) gb_ref[n * 10 + i] = g[198 + i];
    for (int i = 0; i < 3; ++i) gt_ref[n * 3 + i] = g[208 + i];
  }
  auto rel = [](const Tensor& a, const std::vector<double>& ref) {
    std::vector<double> ad(a.data(), a.data() + a.numel());
    return test::compare(ad.data(), ref.data(), a.numel());
  };
  const test::DiffReport r6 = rel(sub1.g6d, g6_ref), rb = rel(sub1.gbetas, gb_ref), rt = rel(sub1.gtransl, gt_ref);
  CHECK_MESSAGE(r6.relative() < 1e-4, r6.str());
  CHECK_MESSAGE(rb.relative() < 1e-4, rb.str());
  CHECK_MESSAGE(rt.relative() < 1e-4, rt.str());
}

TEST_CASE("body tape op: only the outputs reached are differentiated; constant inputs get no gradient") {
  const BodyModel& m = default_body_model();
  Tape tape;
  const Tensor R = random_rotations(2, 22, 3);
  Var r = tape.input(R, true);
  BodyVars out = body_forward(tape, m, r, Var{}, Var{}, {true, &default_halpe_plan()});
  const Tensor dy = test::random_tensor({2, 55, 3}, 4);
  tape.backward(out.joints, &dy);
  // Joints do not depend on vertex skinning: compare with a joints-only request.
  Tape tape2;
  Var r2 = tape2.input(R, true);
  BodyVars out2 = body_forward(tape2, m, r2, Var{}, Var{}, {});
  CHECK_FALSE(out2.keypoints.valid());
  CHECK_FALSE(out2.vertices.valid());
  tape2.backward(out2.joints, &dy);
  CHECK(same_bits(tape.grad(r), tape2.grad(r2)));
}

namespace {

// Rodrigues in double from an axis-angle, written out independently of rotations.h.
void rodrigues_double(const double* aa, double* R) {
  const double th = std::sqrt(aa[0] * aa[0] + aa[1] * aa[1] + aa[2] * aa[2]);
  const double K[9] = {0, -aa[2], aa[1], aa[2], 0, -aa[0], -aa[1], aa[0], 0};
  double K2[9];
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) K2[r * 3 + c] = K[r * 3] * K[c] + K[r * 3 + 1] * K[3 + c] + K[r * 3 + 2] * K[6 + c];
  const double a = th > 1e-12 ? std::sin(th) / th : 1.0, b = th > 1e-12 ? (1 - std::cos(th)) / (th * th) : 0.5;
  for (int i = 0; i < 9; ++i) R[i] = (i % 4 == 0 ? 1.0 : 0.0) + a * K[i] + b * K2[i];
}

std::vector<float> random_floats(size_t n, uint64_t seed, double lo, double hi) {
  const std::vector<double> d = test::random_doubles(n, seed, lo, hi);
  return std::vector<float>(d.begin(), d.end());
}

}  // namespace

TEST_CASE("SMPL-X module state: hand PCA, jaw/eye poses and expression become the defaults, as smplx's forward") {
  const BodyModel m = model_with_posedirs();
  const int V = m.num_vertices;
  SmplxModuleState st;
  st.left_hand_pose = random_floats(6, 11, -1, 1);
  st.right_hand_pose = random_floats(6, 12, -1, 1);
  st.left_hand_components = random_floats(6 * 45, 13, -0.3, 0.3);
  st.right_hand_components = random_floats(6 * 45, 14, -0.3, 0.3);
  st.pose_mean.assign(165, 0.f);
  const std::vector<float> mean_tail = random_floats(99, 15, -0.2, 0.2);
  std::copy(mean_tail.begin(), mean_tail.end(), st.pose_mean.begin() + 66);
  st.jaw_pose = random_floats(3, 16, -0.3, 0.3);
  st.leye_pose = random_floats(3, 17, -0.3, 0.3);
  st.reye_pose = random_floats(3, 18, -0.3, 0.3);
  st.expression = random_floats(10, 19, -1, 1);
  st.expr_dirs = random_floats(size_t(V) * 30, 20, -0.002, 0.002);
  BodyModel applied = m;
  const std::string what = apply_smplx_module_state(applied, st).summary;
  CHECK(contains(what, "left_hand_pose (6 PCA coefficients)"));
  CHECK(contains(what, "jaw_pose"));
  CHECK(contains(what, "expression (10)"));

  // The expectation, independently: every joint's rotation given (22..54 from the full pose in double) to the
  // naive reference on a template moved by the expression.
  std::vector<double> full(165, 0.0);
  for (int k = 0; k < 3; ++k)
    full[66 + k] = st.jaw_pose[k], full[69 + k] = st.leye_pose[k], full[72 + k] = st.reye_pose[k];
  for (int i = 0; i < 45; ++i)
    for (int c = 0; c < 6; ++c) {
      full[75 + i] += double(st.left_hand_pose[c]) * st.left_hand_components[c * 45 + i];
      full[120 + i] += double(st.right_hand_pose[c]) * st.right_hand_components[c * 45 + i];
    }
  for (int i = 66; i < 165; ++i) full[i] += st.pose_mean[i];
  BodyModel moved = m;
  for (size_t r = 0; r < size_t(V) * 3; ++r) {
    double d = m.v_template[r];
    for (int e = 0; e < 10; ++e) d += double(st.expr_dirs[r * 10 + e]) * st.expression[e];
    moved.v_template[r] = float(d);
  }
  const Tensor R22 = random_rotations(1, 22, 21);
  const Tensor betas = test::random_tensor({1, 10}, 22, -1, 1);
  const Tensor transl = test::random_tensor({1, 3}, 23);
  std::vector<double> Rd(55 * 9), bd(10), td(3), vd(size_t(V) * 3), jd(165);
  for (int i = 0; i < 22 * 9; ++i) Rd[i] = R22.data()[i];
  for (int j = 22; j < 55; ++j) rodrigues_double(&full[size_t(j) * 3], &Rd[size_t(j) * 9]);
  for (int i = 0; i < 10; ++i) bd[i] = betas.data()[i];
  for (int i = 0; i < 3; ++i) td[i] = transl.data()[i];
  lbs_reference<double>(moved, Rd.data(), bd.data(), 10, td.data(), vd.data(), jd.data());
  const BodyOutputs out = body_forward(applied, R22, betas, transl, {true, nullptr});
  const test::DiffReport rv =
      test::compare(std::vector<double>(out.vertices.data(), out.vertices.data() + V * 3).data(), vd.data(), V * 3);
  const test::DiffReport rj =
      test::compare(std::vector<double>(out.joints.data(), out.joints.data() + 165).data(), jd.data(), 165);
  CHECK_MESSAGE(rv.relative() < 1e-5, rv.str());
  CHECK_MESSAGE(rj.relative() < 1e-5, rj.str());
  // ... and the state did move the hands and the face: the model without it is far from that.
  const BodyOutputs plain = body_forward(m, R22, betas, transl, {true, nullptr});
  const test::DiffReport moved_by = test::compare(plain.joints, out.joints);
  CHECK(moved_by.max_abs_diff > 1e-3);

  // States that do not fit are errors.
  const auto rejects = [&](SmplxModuleState bad, const std::string& part) {
    BodyModel copy = m;
    try {
      apply_smplx_module_state(copy, bad);
    } catch (const std::invalid_argument& e) {
      return contains(e.what(), part);
    }
    return false;
  };
  SmplxModuleState bad = st;
  bad.jaw_pose.resize(2);
  CHECK(rejects(bad, "jaw_pose has 2 values"));
  bad = st;
  bad.left_hand_components.resize(5 * 45);
  CHECK(rejects(bad, "left_hand_pose"));
  bad = st;
  bad.pose_mean[4] = 0.1f;
  CHECK(rejects(bad, "not zero on joints 0..21"));
  bad = st;
  bad.expr_dirs.clear();
  CHECK(rejects(bad, "needs expr_dirs"));
  bad = st;
  bad.left_hand_components.clear();  // 6 values without components: not the 45 axis-angles of use_pca=False
  CHECK(rejects(bad, "expected 45 axis-angles"));
  // A rejected state leaves the model as it was (the expression check comes after the rotations).
  BodyModel untouched = m;
  bad = st;
  bad.expr_dirs.resize(10);
  CHECK_THROWS_AS(apply_smplx_module_state(untouched, bad), std::invalid_argument);
  CHECK(untouched.default_rotations == m.default_rotations);
  CHECK(untouched.v_template == m.v_template);
}

TEST_CASE("SMPL-X module state: hands_mean without pose_mean, axis-angle hands, and a zero state's bits") {
  // A body whose file has non-zero hand means (the synthetic one's are zero), so that the fallback shows.
  SyntheticBody b = make_synthetic_body();
  for (const char* key : {"hands_meanl", "hands_meanr"}) {
    const std::vector<float> mean = random_floats(45, key[10] == 'l' ? 41 : 42, -0.3, 0.3);
    b.arrays.at(key) = wf::NpyArray::from_float32(mean.data(), {45});
  }
  const BodyModel m = body_model_from_arrays(b.arrays, "synthetic+hands_mean");
  REQUIRE(m.hands_mean.size() == 90);
  const Tensor R22 = random_rotations(1, 22, 43);
  const BodyOutputs plain = body_forward(m, R22, Tensor(), Tensor(), {true, nullptr});

  // A zero state (zero coefficients, poses and expression; no pose_mean: the file's hands_mean) changes no bit.
  SmplxModuleState zero;
  zero.left_hand_pose.assign(6, 0.f);
  zero.right_hand_pose.assign(6, 0.f);
  zero.left_hand_components = random_floats(6 * 45, 44, -0.3, 0.3);
  zero.right_hand_components = random_floats(6 * 45, 45, -0.3, 0.3);
  zero.jaw_pose.assign(3, 0.f);
  zero.expression.assign(10, 0.f);
  BodyModel same = m;
  const AppliedModuleState z_state = apply_smplx_module_state(same, zero);
  CHECK(z_state.expression.empty());
  for (int i = 0; i < 45; ++i) CHECK(z_state.default_pose[size_t(9 + i)] == m.hands_mean[size_t(i)]);  // joint 25..
  const BodyOutputs z = body_forward(same, R22, Tensor(), Tensor(), {true, nullptr});
  CHECK(std::memcmp(z.vertices.data(), plain.vertices.data(), sizeof(float) * size_t(z.vertices.numel())) == 0);
  CHECK(std::memcmp(z.joints.data(), plain.joints.data(), sizeof(float) * size_t(z.joints.numel())) == 0);

  // 45 axis-angles without components (use_pca=False) plus the file's hands_mean, against the reference.
  SmplxModuleState raw;
  raw.left_hand_pose = random_floats(45, 46, -0.4, 0.4);
  BodyModel posed = m;
  CHECK(contains(apply_smplx_module_state(posed, raw).summary, "left_hand_pose (45 axis-angles)"));
  std::vector<double> Rd(55 * 9), bd(10, 0.0), td(3, 0.0), vd(size_t(m.num_vertices) * 3), jd(165);
  for (int i = 0; i < 22 * 9; ++i) Rd[size_t(i)] = R22.data()[i];
  for (int j = 22; j < 55; ++j) {
    double aa[3] = {0, 0, 0};
    for (int k = 0; k < 3; ++k) {
      if (j >= 25 && j < 40)
        aa[k] = double(raw.left_hand_pose[size_t((j - 25) * 3 + k)]) + m.hands_mean[size_t((j - 25) * 3 + k)];
      if (j >= 40) aa[k] = m.hands_mean[size_t((j - 25) * 3 + k)];
    }
    rodrigues_double(aa, &Rd[size_t(j) * 9]);
  }
  lbs_reference<double>(m, Rd.data(), bd.data(), 10, td.data(), vd.data(), jd.data());
  const BodyOutputs out = body_forward(posed, R22, Tensor(), Tensor(), {true, nullptr});
  const test::DiffReport rj =
      test::compare(std::vector<double>(out.joints.data(), out.joints.data() + 165).data(), jd.data(), 165);
  CHECK_MESSAGE(rj.relative() < 1e-5, rj.str());
  CHECK(test::compare(plain.joints, out.joints).max_abs_diff > 1e-3);
}
