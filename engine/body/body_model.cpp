// engine/body/body_model.cpp — loading and validating SMPL-X model arrays, keypoint regressors, the batched
// forward/backward drivers over the per-body kernels of lbs.h, the fused tape op, and the naive reference.
#include "engine/body/body_model.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <memory>
#include <sstream>
#include <stdexcept>

#include "engine/body/lbs.h"
#include "engine/body/rotations.h"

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
    throw FormatError(file, key, "expected shape " + meaning + " = " + shape_str(shown) + ", got " + shape_str(a.shape));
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
  if (a.dtype == wf::DType::f32 || a.dtype == wf::DType::f64 || a.dtype == wf::DType::f16 ||
      a.dtype == wf::DType::bf16)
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
          s += double(m.j_regressor.val[e]) *
               m.shapedirs[(static_cast<size_t>(m.j_regressor.col[e]) * 3 + k) * B + b];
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
        throw FormatError(file, "f", "face index " + std::to_string(fi[i]) + " at flat index " + std::to_string(i) +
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
      throw FormatError(file, "hands_meanl", "hand means need the 55-joint SMPL-X tree, got " + std::to_string(J) +
                                                 " joints");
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
  for (int j = 0; j < J; ++j) m.default_rotations[j * 9] = m.default_rotations[j * 9 + 4] = m.default_rotations[j * 9 + 8] = 1;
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
  const auto hand = [&](const std::vector<float>& coeffs, const std::vector<float>& comps, int first, const char* name) {
    if (coeffs.empty()) return;
    const size_t n = coeffs.size();
    double* dst = &full[static_cast<size_t>(first) * 3];
    if (comps.empty()) {
      if (n != 45) fail(std::string(name) + " has " + std::to_string(n) + " values without components: expected 45 axis-angles");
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

// ---------------------------------------------------------------------------------------------
// Batched drivers

namespace {

// Which vertices a forward skins: all of them (full mesh) or the keypoint plan's subset.
struct VertexSet {
  bool full = false;
  int count = 0;
  const int32_t* ids = nullptr;  // (count), null when full
  int vertex(int i) const { return full ? i : ids[i]; }
};

VertexSet vertex_set(const BodyModel& m, const BodyRequest& req) {
  VertexSet s;
  if (req.vertices) {
    s.full = true;
    s.count = m.num_vertices;
  } else if (req.keypoints) {
    s.count = static_cast<int>(req.keypoints->vertices.size());
    s.ids = req.keypoints->vertices.data();
  }
  return s;
}

struct BatchShapes {
  int64_t N = 0;
  int Jr = 0, nb = 0;
};

BatchShapes check_inputs(const BodyModel& m, const Tensor& rot, const Tensor& betas, const Tensor& transl,
                         const BodyRequest& req) {
  BatchShapes b;
  if (rot.ndim() != 3 || rot.dim(2) != 9 || rot.dim(1) < 1 || rot.dim(1) > m.num_joints)
    throw std::invalid_argument("body_forward: rotations must be (N, Jr, 9) with 1 <= Jr <= " +
                                std::to_string(m.num_joints) + ", got " + rot.shape().str());
  b.N = rot.dim(0);
  b.Jr = static_cast<int>(rot.dim(1));
  if (!betas.empty()) {
    if (betas.ndim() != 2 || betas.dim(0) != b.N || betas.dim(1) > m.num_betas)
      throw std::invalid_argument("body_forward: betas must be (N, nb) with N = " + std::to_string(b.N) +
                                  " and nb <= " + std::to_string(m.num_betas) + ", got " + betas.shape().str());
    b.nb = static_cast<int>(betas.dim(1));
  }
  if (!transl.empty() && (transl.ndim() != 2 || transl.dim(0) != b.N || transl.dim(1) != 3))
    throw std::invalid_argument("body_forward: transl must be (N, 3), got " + transl.shape().str());
  if (req.keypoints && req.keypoints->regressor.cols != m.num_vertices)
    throw std::invalid_argument("body_forward: keypoint regressor does not match the model's vertex count");
  return b;
}

// Forward over N bodies. Outputs: joints (N, J, 3); keypoints (N, K, 3) or null; verts_out (N, S, 3) — the full
// mesh when S = V, else the subset's skinned vertices (scratch); pose_state (N, pose_state_size) and
// vposed (N, S, 3) are saved for the backward (vposed may be null).
void run_forward(const BodyModel& m, const BatchShapes& bs, const float* rot, const float* betas, const float* transl,
                 const BodyRequest& req, const VertexSet& vs, float* joints, float* keypoints, float* verts_out,
                 float* pose_state, float* vposed) {
  const int J = m.num_joints;
  const size_t pss = lbs::pose_state_size(J);
  const KeypointPlan* kp = req.keypoints;
#pragma omp parallel for schedule(static)
  for (int64_t n = 0; n < bs.N; ++n) {
    const lbs::PoseBuffers<float> s = lbs::pose_buffers(pose_state + n * pss, J);
    const float* bet = betas ? betas + n * bs.nb : nullptr;
    const float zero3[3] = {0, 0, 0};
    const float* tr = transl ? transl + n * 3 : zero3;
    lbs::pose_forward<float>(m, rot + n * bs.Jr * 9, bs.Jr, bet, bs.nb, s);
    for (int j = 0; j < J; ++j)
      for (int k = 0; k < 3; ++k) joints[(n * J + j) * 3 + k] = s.tg[j * 3 + k] + tr[k];
    float* vo = verts_out ? verts_out + n * vs.count * 3 : nullptr;
    for (int i = 0; i < vs.count; ++i) {
      float vp_local[3];
      float* vp = vposed ? vposed + (n * vs.count + i) * 3 : vp_local;
      float out[3];
      lbs::skin_vertex<float>(m, vs.vertex(i), s, bet, bs.nb, vp, out);
      for (int k = 0; k < 3; ++k) vo[i * 3 + k] = out[k] + tr[k];
    }
    if (kp) {
      const int K = kp->num_keypoints();
      for (int q = 0; q < K; ++q) {
        float acc[3] = {0, 0, 0};
        for (int32_t e = kp->regressor.row_begin[q]; e < kp->regressor.row_begin[q + 1]; ++e) {
          const int32_t local = vs.full ? kp->regressor.col[e] : kp->local_col[e];
          const float w = kp->regressor.val[e];
          for (int k = 0; k < 3; ++k) acc[k] += w * vo[local * 3 + k];
        }
        for (int k = 0; k < 3; ++k) keypoints[(n * K + q) * 3 + k] = acc[k];
      }
    }
  }
}

// Backward over N bodies: output gradients (any may be null) → adds into drot (N, Jr, 9), dbetas (N, nb),
// dtransl (N, 3) (any may be null).
void run_backward(const BodyModel& m, const BatchShapes& bs, const BodyRequest& req, const VertexSet& vs,
                  const float* pose_state, const float* vposed, const float* djoints, const float* dkp,
                  const float* dverts, float* drot, float* dbetas, float* dtransl) {
  const int J = m.num_joints, P = m.num_pose_features;
  const size_t pss = lbs::pose_state_size(J);
  const KeypointPlan* kp = req.keypoints;
  const bool vertex_grads = (dverts && vs.full) || (dkp && kp);
#pragma omp parallel
  {
    std::vector<float> dA(static_cast<size_t>(J) * 12);                // (J, 12)
    std::vector<float> dpf(static_cast<size_t>(P));                    // (P)
    std::vector<float> scratch(lbs::pose_backward_scratch_size(J));    // (J, 24)
    std::vector<float> g(static_cast<size_t>(vs.count) * 3);           // (S, 3) gradient of each skinned vertex
    std::vector<float> drot_local(static_cast<size_t>(bs.Jr) * 9);     // (Jr, 9)
    std::vector<float> dbeta_local(static_cast<size_t>(bs.nb));        // (nb)
#pragma omp for schedule(static)
    for (int64_t n = 0; n < bs.N; ++n) {
      const lbs::PoseBuffers<float> s = lbs::pose_buffers(const_cast<float*>(pose_state) + n * pss, J);
      std::fill(dA.begin(), dA.end(), 0.0f);
      std::fill(dpf.begin(), dpf.end(), 0.0f);
      std::fill(drot_local.begin(), drot_local.end(), 0.0f);
      std::fill(dbeta_local.begin(), dbeta_local.end(), 0.0f);
      float dt[3] = {0, 0, 0};
      if (djoints)
        for (int j = 0; j < J; ++j)
          for (int k = 0; k < 3; ++k) dt[k] += djoints[(n * J + j) * 3 + k];
      if (vertex_grads) {
        // Gradient of every skinned vertex: its own output gradient plus the regressor's transpose.
        if (dverts && vs.full)
          std::copy(dverts + n * vs.count * 3, dverts + (n + 1) * vs.count * 3, g.begin());
        else
          std::fill(g.begin(), g.end(), 0.0f);
        if (dkp && kp) {
          const int K = kp->num_keypoints();
          for (int q = 0; q < K; ++q)
            for (int32_t e = kp->regressor.row_begin[q]; e < kp->regressor.row_begin[q + 1]; ++e) {
              const int32_t local = vs.full ? kp->regressor.col[e] : kp->local_col[e];
              const float w = kp->regressor.val[e];
              for (int k = 0; k < 3; ++k) g[local * 3 + k] += w * dkp[(n * K + q) * 3 + k];
            }
        }
        for (int i = 0; i < vs.count; ++i) {
          const float* gi = &g[static_cast<size_t>(i) * 3];
          if (gi[0] == 0.0f && gi[1] == 0.0f && gi[2] == 0.0f) continue;  // untouched vertex: adds nothing
          for (int k = 0; k < 3; ++k) dt[k] += gi[k];  // out_v = M_v·vp + transl
          lbs::skin_vertex_backward<float>(m, vs.vertex(i), s, vposed + (n * vs.count + i) * 3, gi, dA.data(),
                                           dpf.data(), dbeta_local.data(), bs.nb);
        }
      }
      lbs::pose_backward<float>(m, s, djoints ? djoints + n * J * 3 : nullptr, dA.data(), dpf.data(),
                                drot_local.data(), bs.Jr, dbeta_local.data(), bs.nb, scratch.data());
      if (drot)
        for (int i = 0; i < bs.Jr * 9; ++i) drot[n * bs.Jr * 9 + i] += drot_local[i];
      if (dbetas)
        for (int b = 0; b < bs.nb; ++b) dbetas[n * bs.nb + b] += dbeta_local[b];
      if (dtransl)
        for (int k = 0; k < 3; ++k) dtransl[n * 3 + k] += dt[k];
    }
  }
}

}  // namespace

BodyOutputs body_forward(const BodyModel& m, const Tensor& rotations, const Tensor& betas, const Tensor& transl,
                         const BodyRequest& req) {
  const BatchShapes bs = check_inputs(m, rotations, betas, transl, req);
  const VertexSet vs = vertex_set(m, req);
  const Tensor rot_c = rotations.contiguous();
  const Tensor bet_c = betas.empty() ? Tensor() : betas.contiguous();
  const Tensor tr_c = transl.empty() ? Tensor() : transl.contiguous();
  BodyOutputs out;
  out.joints = Tensor({bs.N, m.num_joints, 3});
  if (req.keypoints) out.keypoints = Tensor({bs.N, req.keypoints->num_keypoints(), 3});
  Tensor verts({bs.N, vs.count, 3});  // (N, S, 3): the full mesh when requested, else scratch
  std::vector<float> pose_state(static_cast<size_t>(bs.N) * lbs::pose_state_size(m.num_joints));
  run_forward(m, bs, rot_c.data(), bet_c.empty() ? nullptr : bet_c.data(), tr_c.empty() ? nullptr : tr_c.data(), req,
              vs, out.joints.data(), req.keypoints ? out.keypoints.data() : nullptr, verts.data(), pose_state.data(),
              nullptr);
  if (req.vertices) out.vertices = verts;
  return out;
}

BodyVars body_forward(Tape& tape, const BodyModel& m, Var rotations, Var betas, Var transl, const BodyRequest& req) {
  const Tensor rot_c = tape.value(rotations).contiguous();
  const Tensor bet_c = betas.valid() ? tape.value(betas).contiguous() : Tensor();
  const Tensor tr_c = transl.valid() ? tape.value(transl).contiguous() : Tensor();
  const BatchShapes bs = check_inputs(m, rot_c, bet_c, tr_c, req);
  const VertexSet vs = vertex_set(m, req);
  const int J = m.num_joints;
  const int K = req.keypoints ? req.keypoints->num_keypoints() : 0;
  Arena& arena = tape.arena();

  // packed: [joints (N, J, 3) | keypoints (N, K, 3) | vertices (N, V, 3) when requested].
  const int64_t n_joints = bs.N * J * 3, n_kp = bs.N * K * 3, n_verts = req.vertices ? bs.N * vs.count * 3 : 0;
  Tensor packed = arena.alloc(Shape{n_joints + n_kp + n_verts});
  Tensor subset_verts = req.vertices ? Tensor() : arena.alloc(Shape{bs.N, vs.count, 3});  // (N, S, 3) scratch
  Tensor pose_state = arena.alloc(Shape{bs.N, static_cast<int64_t>(lbs::pose_state_size(J))});
  Tensor vposed = arena.alloc(Shape{bs.N, vs.count, 3});  // (N, S, 3) posed rest vertices, for the backward
  float* verts_out = req.vertices ? packed.data() + n_joints + n_kp : subset_verts.data();
  run_forward(m, bs, rot_c.data(), bet_c.empty() ? nullptr : bet_c.data(), tr_c.empty() ? nullptr : tr_c.data(), req,
              vs, packed.data(), K ? packed.data() + n_joints : nullptr, verts_out, pose_state.data(), vposed.data());

  std::vector<Var> inputs{rotations};
  if (betas.valid()) inputs.push_back(betas);
  if (transl.valid()) inputs.push_back(transl);
  // Which outputs the reverse sweep reached (set by the view nodes, which run before the packed node).
  auto reached = std::make_shared<std::array<bool, 3>>(std::array<bool, 3>{false, false, false});
  const BodyModel* model = &m;
  const BodyRequest request = req;
  Var packed_var = tape.record(packed, inputs, [=](Tape& t, const Tensor& dy) {
    Tensor* gr = t.grad_for(rotations);
    Tensor* gb = betas.valid() ? t.grad_for(betas) : nullptr;
    Tensor* gt = transl.valid() ? t.grad_for(transl) : nullptr;
    const float* d = dy.data();
    run_backward(*model, bs, request, vs, pose_state.data(), vposed.data(), (*reached)[0] ? d : nullptr,
                 (*reached)[1] ? d + n_joints : nullptr, (*reached)[2] ? d + n_joints + n_kp : nullptr,
                 gr ? gr->data() : nullptr, gb ? gb->data() : nullptr, gt ? gt->data() : nullptr);
  });
  auto view = [&](int which, int64_t offset, const Shape& shape) {
    const int64_t count = shape.numel();
    return tape.record(Tensor::wrap(packed.data() + offset, shape), {packed_var},
                       [=](Tape& t, const Tensor& dy) {
                         Tensor* g = t.grad_for(packed_var);
                         if (!g) return;
                         (*reached)[which] = true;
                         float* gp = g->data() + offset;
                         const float* dp = dy.data();
                         for (int64_t i = 0; i < count; ++i) gp[i] += dp[i];
                       });
  };
  BodyVars out;
  out.joints = view(0, 0, Shape{bs.N, J, 3});
  if (K) out.keypoints = view(1, n_joints, Shape{bs.N, K, 3});
  if (req.vertices) out.vertices = view(2, n_joints + n_kp, Shape{bs.N, vs.count, 3});
  return out;
}

// ---------------------------------------------------------------------------------------------
// Naive reference

template <class T>
void lbs_reference(const BodyModel& m, const T* rotations, const T* betas, int nb, const T* transl, T* vertices,
                   T* joints) {
  const int V = m.num_vertices, J = m.num_joints, B = m.num_betas, P = m.num_pose_features;
  // v_shaped = v_template + shapedirs·β                                          (V, 3)
  std::vector<T> v_shaped(static_cast<size_t>(V) * 3);
  for (int v = 0; v < V; ++v)
    for (int k = 0; k < 3; ++k) {
      T acc = T(m.v_template[v * 3 + k]);
      for (int b = 0; b < nb; ++b) acc += T(m.shapedirs[(static_cast<size_t>(v) * 3 + k) * B + b]) * betas[b];
      v_shaped[v * 3 + k] = acc;
    }
  // J = J_regressor·v_shaped                                                      (J, 3)
  std::vector<T> Jrest(static_cast<size_t>(J) * 3, T(0));
  for (int j = 0; j < J; ++j)
    for (int32_t e = m.j_regressor.row_begin[j]; e < m.j_regressor.row_begin[j + 1]; ++e)
      for (int k = 0; k < 3; ++k) Jrest[j * 3 + k] += T(m.j_regressor.val[e]) * v_shaped[m.j_regressor.col[e] * 3 + k];
  // v_posed = v_shaped + posedirs·(R_{1..} − I)                                    (V, 3)
  std::vector<T> pf(static_cast<size_t>(P));
  for (int j = 1; j < J; ++j)
    for (int i = 0; i < 9; ++i) pf[(j - 1) * 9 + i] = rotations[j * 9 + i] - (i % 4 == 0 ? T(1) : T(0));
  std::vector<T> v_posed = v_shaped;
  for (size_t r = 0; r < static_cast<size_t>(V) * 3; ++r)
    for (int p = 0; p < P; ++p) v_posed[r] += T(m.posedirs_vmajor[r * P + p]) * pf[p];
  // 4×4 chain: G_j = G_p·[[R_j, J_j − J_p], [0, 1]]                                (J, 16)
  std::vector<T> G(static_cast<size_t>(J) * 16, T(0));
  for (int j = 0; j < J; ++j) {
    T L[16] = {};
    const int p = m.parents[j];
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) L[r * 4 + c] = rotations[j * 9 + r * 3 + c];
      L[r * 4 + 3] = Jrest[j * 3 + r] - (p >= 0 ? Jrest[p * 3 + r] : T(0));
    }
    L[15] = 1;
    if (p < 0) {
      for (int i = 0; i < 16; ++i) G[j * 16 + i] = L[i];
    } else {
      for (int r = 0; r < 4; ++r)
        for (int c = 0; c < 4; ++c) {
          T acc = 0;
          for (int q = 0; q < 4; ++q) acc += G[p * 16 + r * 4 + q] * L[q * 4 + c];
          G[j * 16 + r * 4 + c] = acc;
        }
    }
  }
  // A_j = G_j − [0 | G_j·[J_j; 0]]                                                 (J, 16)
  std::vector<T> A = G;
  for (int j = 0; j < J; ++j)
    for (int r = 0; r < 4; ++r) {
      T acc = 0;
      for (int q = 0; q < 3; ++q) acc += G[j * 16 + r * 4 + q] * Jrest[j * 3 + q];
      A[j * 16 + r * 4 + 3] -= acc;
    }
  // T_v = Σ_j W_vj·A_j (dense), v = T_v·[v_posed; 1] + transl                     (V, 3)
  for (int v = 0; v < V; ++v) {
    T Tv[16] = {};
    for (int j = 0; j < J; ++j)
      for (int i = 0; i < 16; ++i) Tv[i] += T(m.weights[static_cast<size_t>(v) * J + j]) * A[j * 16 + i];
    for (int r = 0; r < 3; ++r)
      vertices[v * 3 + r] = Tv[r * 4] * v_posed[v * 3] + Tv[r * 4 + 1] * v_posed[v * 3 + 1] +
                            Tv[r * 4 + 2] * v_posed[v * 3 + 2] + Tv[r * 4 + 3] + transl[r];
  }
  for (int j = 0; j < J; ++j)
    for (int r = 0; r < 3; ++r) joints[j * 3 + r] = G[j * 16 + r * 4 + 3] + transl[r];
}

template void lbs_reference<float>(const BodyModel&, const float*, const float*, int, const float*, float*, float*);
template void lbs_reference<double>(const BodyModel&, const double*, const double*, int, const double*, double*,
                                    double*);

}  // namespace stacom::body
