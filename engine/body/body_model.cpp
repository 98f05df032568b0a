// engine/body/body_model.cpp — loading and validating SMPL-X model arrays (and the module state a release
// checkpoint carries), and keypoint regressors. The forward is in body_forward.cpp, its naive reference in
// reference/body_model_ref.h.
#include "engine/body/body_model.h"

#include <algorithm>
#include <filesystem>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include "engine/body/rotations.h"
#include "engine/body/synthetic_body.h"

namespace stacom::body {

// ---------------------------------------------------------------------------------------------
// SparseRows

SparseRows SparseRows::from_dense(const float* dense, int rows, int cols) {
  SparseRows s;
  s.rows = rows;
  s.cols = cols;
  s.row_begin.assign(static_cast<size_t>(rows) + 1, 0);
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < cols; ++c) {
      const float v = dense[static_cast<size_t>(r) * cols + c];
      if (v != 0.0f) {
        s.col.push_back(c);
        s.val.push_back(v);
      }
    }
    s.row_begin[static_cast<size_t>(r) + 1] = static_cast<int32_t>(s.col.size());
  }
  return s;
}

std::vector<float> SparseRows::to_dense() const {
  std::vector<float> d(static_cast<size_t>(rows) * cols, 0.0f);
  for (int r = 0; r < rows; ++r)
    for (int32_t e = row_begin[r]; e < row_begin[r + 1]; ++e) d[static_cast<size_t>(r) * cols + col[e]] = val[e];
  return d;
}

// ---------------------------------------------------------------------------------------------
// Loading

namespace {

using wf::FormatError;
using wf::NpyArray;

std::string shape_str(const std::vector<int64_t>& s) {
  std::ostringstream o;
  o << "(";
  for (size_t i = 0; i < s.size(); ++i) o << (i ? ", " : "") << s[i];
  if (s.size() == 1) o << ",";
  o << ")";
  return o.str();
}

const NpyArray& need(const std::map<std::string, NpyArray>& a, const std::string& key, const std::string& file) {
  auto it = a.find(key);
  if (it == a.end())
    throw FormatError(file, key,
                      "missing key (an SMPL-X model needs v_template, f, J_regressor, kintree_table, weights, "
                      "posedirs, shapedirs)");
  return it->second;
}

// `want` uses −1 for "any extent"; `meaning` spells the expectation, e.g. "(V, 3)".
void expect_shape(const NpyArray& a, const std::vector<int64_t>& want, const std::string& meaning,
                  const std::string& file, const std::string& key) {
  bool ok = a.shape.size() == want.size();
  for (size_t i = 0; ok && i < want.size(); ++i) ok = want[i] < 0 || a.shape[i] == want[i];
  if (!ok) {
    std::vector<int64_t> shown = want;
    throw FormatError(file, key,
                      "expected shape " + meaning + " = " + shape_str(shown) + ", got " + shape_str(a.shape));
  }
}

std::vector<float> finite_floats(const NpyArray& a, const std::string& file, const std::string& key) {
  if (a.dtype != wf::DType::f32 && a.dtype != wf::DType::f64 && a.dtype != wf::DType::f16)
    throw FormatError(file, key, std::string("expected a float32 or float64 array, got ") + wf::dtype_name(a.dtype));
  std::vector<float> v = a.to_float32();
  for (size_t i = 0; i < v.size(); ++i)
    if (!std::isfinite(v[i])) throw FormatError(file, key, "non-finite value at flat index " + std::to_string(i));
  return v;
}

std::vector<int64_t> integers(const NpyArray& a, const std::string& file, const std::string& key) {
  if (a.dtype == wf::DType::f32 || a.dtype == wf::DType::f64 || a.dtype == wf::DType::f16 || a.dtype == wf::DType::bf16)
    throw FormatError(file, key, std::string("expected an integer array, got ") + wf::dtype_name(a.dtype));
  return a.to_int64();
}

// Derived: joint regression of the template and of the shape directions (j_template, j_shapedirs).
void regress_joint_templates(BodyModel& m) {
  const int J = m.num_joints, B = m.num_betas;
  m.j_template.assign(static_cast<size_t>(J) * 3, 0.0f);
  m.j_shapedirs.assign(static_cast<size_t>(J) * 3 * B, 0.0f);
  for (int j = 0; j < J; ++j)
    for (int k = 0; k < 3; ++k) {
      double acc = 0;  // double: a one-off precomputation, kept as exact as float storage allows
      for (int32_t e = m.j_regressor.row_begin[j]; e < m.j_regressor.row_begin[j + 1]; ++e)
        acc += double(m.j_regressor.val[e]) * m.v_template[static_cast<size_t>(m.j_regressor.col[e]) * 3 + k];
      m.j_template[static_cast<size_t>(j) * 3 + k] = static_cast<float>(acc);
      for (int b = 0; b < B; ++b) {
        double s = 0;
        for (int32_t e = m.j_regressor.row_begin[j]; e < m.j_regressor.row_begin[j + 1]; ++e)
          s += double(m.j_regressor.val[e]) * m.shapedirs[(static_cast<size_t>(m.j_regressor.col[e]) * 3 + k) * B + b];
        m.j_shapedirs[(static_cast<size_t>(j) * 3 + k) * B + b] = static_cast<float>(s);
      }
    }
}

}  // namespace

BodyModel body_model_from_arrays(const std::map<std::string, NpyArray>& arrays, const std::string& file,
                                 const BodyModelOptions& options) {
  BodyModel m;
  m.source = file;

  // v_template (V, 3).
  const NpyArray& vt = need(arrays, "v_template", file);
  expect_shape(vt, {-1, 3}, "(V, 3)", file, "v_template");
  if (vt.shape[0] < 1) throw FormatError(file, "v_template", "expected at least one vertex");
  const int V = static_cast<int>(vt.shape[0]);
  m.num_vertices = V;
  m.v_template = finite_floats(vt, file, "v_template");

  // kintree_table (2, J): row 0 holds the parents; the root's entry is ignored (smplx sets it to −1).
  const NpyArray& kt = need(arrays, "kintree_table", file);
  expect_shape(kt, {2, -1}, "(2, J)", file, "kintree_table");
  const int J = static_cast<int>(kt.shape[1]);
  if (J < 1) throw FormatError(file, "kintree_table", "expected at least one joint");
  m.num_joints = J;
  {
    const std::vector<int64_t> k = integers(kt, file, "kintree_table");
    m.parents.assign(J, -1);
    for (int j = 1; j < J; ++j) {
      const int64_t p = k[static_cast<size_t>(j)];
      if (p < 0 || p >= j)
        throw FormatError(file, "kintree_table",
                          "joint " + std::to_string(j) + " has parent " + std::to_string(p) +
                              ": the parents must form a tree listed parents first (0 <= parent < joint)");
      m.parents[j] = static_cast<int32_t>(p);
    }
  }

  // f (F, 3) with indices in [0, V).
  const NpyArray& f = need(arrays, "f", file);
  expect_shape(f, {-1, 3}, "(F, 3)", file, "f");
  {
    const std::vector<int64_t> fi = integers(f, file, "f");
    m.faces.resize(fi.size());
    for (size_t i = 0; i < fi.size(); ++i) {
      if (fi[i] < 0 || fi[i] >= V)
        throw FormatError(file, "f",
                          "face index " + std::to_string(fi[i]) + " at flat index " + std::to_string(i) +
                              " outside [0, " + std::to_string(V) + ")");
      m.faces[i] = static_cast<int32_t>(fi[i]);
    }
  }

  // J_regressor (J, V).
  const NpyArray& jr = need(arrays, "J_regressor", file);
  expect_shape(jr, {J, V}, "(J, V)", file, "J_regressor");
  m.j_regressor = SparseRows::from_dense(finite_floats(jr, file, "J_regressor").data(), J, V);

  // weights (V, J).
  const NpyArray& w = need(arrays, "weights", file);
  expect_shape(w, {V, J}, "(V, J)", file, "weights");
  m.weights = finite_floats(w, file, "weights");
  m.weights_sparse = SparseRows::from_dense(m.weights.data(), V, J);

  // posedirs (V, 3, 9·(J − 1)) → (V·3, P), which is already vertex-major in C order.
  const int P = 9 * (J - 1);
  m.num_pose_features = P;
  const NpyArray& pd = need(arrays, "posedirs", file);
  expect_shape(pd, {V, 3, P}, "(V, 3, 9*(J-1))", file, "posedirs");
  m.posedirs_vmajor = finite_floats(pd, file, "posedirs");
  m.posedirs_all_zero =
      std::all_of(m.posedirs_vmajor.begin(), m.posedirs_vmajor.end(), [](float x) { return x == 0.0f; });

  // shapedirs (V, 3, S): S = 400 → 300 shape + 100 expression (SMPL-X 1.1); S < 300 → 10 + (S − 10) (1.0).
  const NpyArray& sd = need(arrays, "shapedirs", file);
  expect_shape(sd, {V, 3, -1}, "(V, 3, S)", file, "shapedirs");
  const int S = static_cast<int>(sd.shape[2]);
  if (S < 1) throw FormatError(file, "shapedirs", "expected at least one shape direction");
  m.shape_coeffs_in_file = S >= 300 ? 300 : std::min(S, 10);
  m.expression_coeffs_in_file = S - m.shape_coeffs_in_file;
  m.num_betas = std::max(0, std::min(options.num_betas, m.shape_coeffs_in_file));
  {
    const std::vector<float> all = finite_floats(sd, file, "shapedirs");
    const int B = m.num_betas;
    m.shapedirs.assign(static_cast<size_t>(V) * 3 * B, 0.0f);
    for (size_t r = 0; r < static_cast<size_t>(V) * 3; ++r)
      for (int b = 0; b < B; ++b) m.shapedirs[r * B + b] = all[r * S + b];
  }

  // Hands (optional, SMPL-X only): components (45, 45), means (45,).
  const bool has_hands = arrays.count("hands_meanl") && arrays.count("hands_meanr");
  if (has_hands) {
    const NpyArray& ml = arrays.at("hands_meanl");
    const NpyArray& mr = arrays.at("hands_meanr");
    expect_shape(ml, {45}, "(45,)", file, "hands_meanl");
    expect_shape(mr, {45}, "(45,)", file, "hands_meanr");
    if (J != kSmplxJoints)
      throw FormatError(file, "hands_meanl",
                        "hand means need the 55-joint SMPL-X tree, got " + std::to_string(J) + " joints");
    m.hands_mean = finite_floats(ml, file, "hands_meanl");
    const std::vector<float> r = finite_floats(mr, file, "hands_meanr");
    m.hands_mean.insert(m.hands_mean.end(), r.begin(), r.end());
  }
  for (const char* key : {"hands_componentsl", "hands_componentsr"}) {
    auto it = arrays.find(key);
    if (it == arrays.end()) continue;
    expect_shape(it->second, {45, 45}, "(45, 45)", file, key);
    (std::string(key).back() == 'l' ? m.hands_components_left : m.hands_components_right) =
        finite_floats(it->second, file, key);
  }

  regress_joint_templates(m);

  // Default rotations: identity; with hand means, joints 25..54 take batch_rodrigues(hands_mean) as smplx does
  // with flat_hand_mean=False and zero PCA coefficients.
  m.default_rotations.assign(static_cast<size_t>(J) * 9, 0.0f);
  for (int j = 0; j < J; ++j)
    m.default_rotations[j * 9] = m.default_rotations[j * 9 + 4] = m.default_rotations[j * 9 + 8] = 1;
  if (!m.hands_mean.empty())
    for (int h = 0; h < 30; ++h) axis_angle_to_matrix(&m.hands_mean[h * 3], &m.default_rotations[(25 + h) * 9]);
  return m;
}

bool SmplxModuleState::empty() const {
  for (const std::vector<float>* v : {&left_hand_pose, &right_hand_pose, &left_hand_components, &right_hand_components,
                                      &pose_mean, &jaw_pose, &leye_pose, &reye_pose, &expression, &expr_dirs})
    if (!v->empty()) return false;
  return true;
}

AppliedModuleState apply_smplx_module_state(BodyModel& m, const SmplxModuleState& st) {
  const auto fail = [](const std::string& what) { throw std::invalid_argument("SMPL-X module state: " + what); };
  if (m.num_joints != kSmplxJoints)
    fail("needs the 55-joint SMPL-X tree, the body has " + std::to_string(m.num_joints) + " joints");
  // Everything is computed first and written to the model at the end, so that an error leaves it as it was.
  // full (55·3): smplx's full_pose of the joints a caller does not give, pose_mean added below.
  std::vector<double> full(static_cast<size_t>(kSmplxJoints) * 3, 0.0);
  AppliedModuleState out;
  const auto note = [&](const std::string& what) { out.summary += (out.summary.empty() ? "" : ", ") + what; };
  const auto take3 = [&](const std::vector<float>& v, int joint, const char* name) {
    if (v.empty()) return;
    if (v.size() != 3) fail(std::string(name) + " has " + std::to_string(v.size()) + " values, expected 3");
    for (int k = 0; k < 3; ++k) full[static_cast<size_t>(joint) * 3 + k] = v[static_cast<size_t>(k)];
    note(name);
  };
  take3(st.jaw_pose, 22, "jaw_pose");
  take3(st.leye_pose, 23, "leye_pose");
  take3(st.reye_pose, 24, "reye_pose");
  // A hand into joints first..first+14: coefficients · components (smplx einsum 'bi,ij->bj'), or the 45
  // axis-angles themselves when there are no components (use_pca=False).
  const auto hand = [&](const std::vector<float>& coeffs, const std::vector<float>& comps, int first,
                        const char* name) {
    if (coeffs.empty()) return;
    const size_t n = coeffs.size();
    double* dst = &full[static_cast<size_t>(first) * 3];
    if (comps.empty()) {
      if (n != 45)
        fail(std::string(name) + " has " + std::to_string(n) + " values without components: expected 45 axis-angles");
      for (size_t i = 0; i < 45; ++i) dst[i] = coeffs[i];
      note(std::string(name) + " (45 axis-angles)");
      return;
    }
    if (comps.size() != n * 45)
      fail(std::string(name) + ": " + std::to_string(n) + " PCA coefficients need (" + std::to_string(n) +
           ", 45) components, got " + std::to_string(comps.size()) + " values");
    for (size_t i = 0; i < 45; ++i) {
      double a = 0;
      for (size_t c = 0; c < n; ++c) a += double(coeffs[c]) * comps[c * 45 + i];
      dst[i] = a;
    }
    note(std::string(name) + " (" + std::to_string(n) + " PCA coefficients)");
  };
  hand(st.left_hand_pose, st.left_hand_components, 25, "left_hand_pose");
  hand(st.right_hand_pose, st.right_hand_components, 40, "right_hand_pose");
  if (!st.pose_mean.empty()) {
    if (st.pose_mean.size() != full.size())
      fail("pose_mean has " + std::to_string(st.pose_mean.size()) + " values, expected 165");
    for (size_t i = 0; i < 66; ++i)
      if (st.pose_mean[i] != 0.f) fail("pose_mean is not zero on joints 0..21 (those are the networks' prediction)");
    for (size_t i = 66; i < full.size(); ++i) full[i] += st.pose_mean[i];
    note("pose_mean");
  } else if (!m.hands_mean.empty()) {
    for (size_t i = 0; i < 90; ++i) full[75 + i] += m.hands_mean[i];  // flat_hand_mean=False
  }
  std::vector<float> rotations = m.default_rotations;  // (J, 9)
  out.default_pose.resize(static_cast<size_t>(kSmplxJoints - kSmplxBodyJoints) * 3);
  for (int j = kSmplxBodyJoints; j < kSmplxJoints; ++j) {
    float aa[3];
    for (int k = 0; k < 3; ++k) {
      aa[k] = static_cast<float>(full[static_cast<size_t>(j) * 3 + k]);
      out.default_pose[static_cast<size_t>(j - kSmplxBodyJoints) * 3 + k] = aa[k];
    }
    axis_angle_to_matrix(aa, &rotations[static_cast<size_t>(j) * 9]);  // smplx batch_rodrigues, float32
  }
  std::vector<float> v_template;  // the moved template, when the expression is not zero
  if (!st.expression.empty()) {
    const size_t E = st.expression.size(), V = static_cast<size_t>(m.num_vertices);
    const bool zero = std::all_of(st.expression.begin(), st.expression.end(), [](float x) { return x == 0.f; });
    if (!zero) {
      if (st.expr_dirs.size() != V * 3 * E)
        fail("a non-zero expression needs expr_dirs (V, 3, " + std::to_string(E) + ") for the body's " +
             std::to_string(V) + " vertices, got " + std::to_string(st.expr_dirs.size()) + " values");
      v_template = m.v_template;
      for (size_t r = 0; r < V * 3; ++r) {
        double d = 0;
        for (size_t e = 0; e < E; ++e) d += double(st.expr_dirs[r * E + e]) * st.expression[e];
        v_template[r] = static_cast<float>(double(m.v_template[r]) + d);
      }
      out.expression = st.expression;
    }
    note("expression (" + std::to_string(E) + (zero ? ", all zero)" : ")"));
  }
  m.default_rotations = std::move(rotations);
  if (!v_template.empty()) {
    m.v_template = std::move(v_template);
    regress_joint_templates(m);
  }
  if (out.summary.empty()) out.summary = "nothing";
  return out;
}

BodyModel load_body_model(const std::string& npz_path, const BodyModelOptions& options) {
  wf::NpzReader reader(npz_path);
  std::map<std::string, NpyArray> arrays;
  for (const char* key : {"v_template", "f", "J_regressor", "kintree_table", "weights", "posedirs", "shapedirs"}) {
    if (!reader.has(key))
      throw FormatError(npz_path, key,
                        "missing key (an SMPL-X model needs v_template, f, J_regressor, kintree_table, weights, "
                        "posedirs, shapedirs)");
    arrays.emplace(key, reader.read(key));
  }
  for (const char* key : {"hands_componentsl", "hands_componentsr", "hands_meanl", "hands_meanr"})
    if (reader.has(key)) arrays.emplace(key, reader.read(key));
  return body_model_from_arrays(arrays, npz_path, options);
}

// ---------------------------------------------------------------------------------------------
// Keypoint regressors

KeypointPlan make_keypoint_plan(const BodyModel& model, SparseRows regressor) {
  if (regressor.cols != model.num_vertices)
    throw std::invalid_argument("keypoint regressor has " + std::to_string(regressor.cols) + " columns, the model " +
                                std::to_string(model.num_vertices) + " vertices");
  KeypointPlan plan;
  plan.vertices = regressor.col;
  std::sort(plan.vertices.begin(), plan.vertices.end());
  plan.vertices.erase(std::unique(plan.vertices.begin(), plan.vertices.end()), plan.vertices.end());
  plan.local_col.resize(regressor.col.size());
  for (size_t e = 0; e < regressor.col.size(); ++e)
    plan.local_col[e] = static_cast<int32_t>(
        std::lower_bound(plan.vertices.begin(), plan.vertices.end(), regressor.col[e]) - plan.vertices.begin());
  plan.regressor = std::move(regressor);
  return plan;
}

SparseRows load_keypoint_regressor(const std::string& npy_path, int num_vertices) {
  const NpyArray a = wf::read_npy(npy_path);
  if (a.shape.size() != 2 || a.shape[1] != num_vertices || a.shape[0] < 1)
    throw FormatError(npy_path, "regressor",
                      "expected shape (K, V) with V = " + std::to_string(num_vertices) + ", got " + shape_str(a.shape));
  const std::vector<float> d = finite_floats(a, npy_path, "regressor");
  return SparseRows::from_dense(d.data(), static_cast<int>(a.shape[0]), num_vertices);
}

std::string halpe_regressor_path(const std::string& body_npz, const std::string& regressor_npy) {
  if (!regressor_npy.empty()) return regressor_npy;
  return (std::filesystem::path(body_npz).parent_path() / "J_regressor_halpe_smplx.npy").string();
}

KeypointPlan load_halpe_plan(const BodyModel& model, const std::string& body_npz, const std::string& regressor_npy) {
  const std::string path = halpe_regressor_path(body_npz, regressor_npy);
  if (!std::filesystem::is_regular_file(path))
    throw wf::FormatError(path, "file",
                          "the Halpe-26 regressor for the body model is missing (give it with --halpe-regressor)");
  KeypointPlan plan = make_keypoint_plan(model, load_keypoint_regressor(path, model.num_vertices));
  if (plan.num_keypoints() != kHalpeKeypoints)
    throw wf::FormatError(path, "regressor",
                          "expected " + std::to_string(kHalpeKeypoints) + " Halpe keypoints, got " +
                              std::to_string(plan.num_keypoints()));
  return plan;
}

}  // namespace stacom::body
