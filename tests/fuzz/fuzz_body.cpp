// tests/fuzz/fuzz_body.cpp — fuzz entry point of the SMPL-X body loader (body::load_body_model of an .npz). An
// accepted model is checked for the invariants the forward relies on and, when small, posed once.
#include <omp.h>

#include <cmath>
#include <string>

#include "engine/body/body_model.h"
#include "tests/fuzz/fuzz_support.h"
#include "tests/fuzz/fuzz_targets.h"
#include "weights_format/npy.h"

namespace stacom::fuzz {

namespace {

void check_sparse(const body::SparseRows& s, int rows, int cols, const char* what) {
  const char* target = "body";
  if (s.rows != rows || s.cols != cols || s.row_begin.size() != size_t(rows) + 1 || s.row_begin[0] != 0 ||
      size_t(s.row_begin[rows]) != s.col.size() || s.col.size() != s.val.size())
    invariant_failed(target, std::string(what) + ": inconsistent sparse layout");
  for (int r = 0; r < rows; ++r)
    if (s.row_begin[r] > s.row_begin[r + 1]) invariant_failed(target, std::string(what) + ": rows out of order");
  for (int32_t c : s.col)
    if (c < 0 || c >= cols)
      invariant_failed(target, std::string(what) + ": column " + std::to_string(c) + " out of range");
}

void check_body(const body::BodyModel& m) {
  const char* target = "body";
  const int V = m.num_vertices, J = m.num_joints, B = m.num_betas, P = m.num_pose_features;
  if (V < 1 || J < 1 || B < 0 || P != 9 * (J - 1)) invariant_failed(target, "bad sizes");
  const auto sized = [&](size_t got, int64_t want, const char* what) {
    if (int64_t(got) != want)
      invariant_failed(target,
                       std::string(what) + " has " + std::to_string(got) + " values, expected " + std::to_string(want));
  };
  sized(m.parents.size(), J, "parents");
  sized(m.v_template.size(), int64_t(V) * 3, "v_template");
  sized(m.shapedirs.size(), int64_t(V) * 3 * B, "shapedirs");
  sized(m.posedirs_vmajor.size(), int64_t(V) * 3 * P, "posedirs");
  sized(m.weights.size(), int64_t(V) * J, "weights");
  sized(m.j_template.size(), int64_t(J) * 3, "j_template");
  sized(m.j_shapedirs.size(), int64_t(J) * 3 * B, "j_shapedirs");
  sized(m.default_rotations.size(), int64_t(J) * 9, "default_rotations");
  if (m.faces.size() % 3 != 0) invariant_failed(target, "faces not a multiple of 3");
  if (m.parents[0] != -1) invariant_failed(target, "root parent is not -1");
  for (int j = 1; j < J; ++j)
    if (m.parents[j] < 0 || m.parents[j] >= j) invariant_failed(target, "parents are not a tree listed parents first");
  for (int32_t f : m.faces)
    if (f < 0 || f >= V) invariant_failed(target, "face index " + std::to_string(f) + " out of range");
  for (float x : m.default_rotations)
    if (!std::isfinite(x)) invariant_failed(target, "non-finite default rotation");
  check_sparse(m.j_regressor, J, V, "J_regressor");
  check_sparse(m.weights_sparse, V, J, "weights");
  if (!m.hands_mean.empty()) sized(m.hands_mean.size(), 90, "hands_mean");
  for (const std::vector<float>* c : {&m.hands_components_left, &m.hands_components_right})
    if (!c->empty()) sized(c->size(), 45 * 45, "hands_components");
}

}  // namespace

int run_body_input(const uint8_t* data, size_t size) {
  omp_set_num_threads(1);  // a forward of a handful of vertices: waking a thread team would cost more
  const std::string path = write_scratch("body.npz", data, size);
  try {
    const body::BodyModel m = body::load_body_model(path);
    check_body(m);
    // One body in its rest pose (the joints past the first take the defaults); small models only, so that a
    // mutated input with many vertices does not make the fuzzer slow.
    if (int64_t(m.num_vertices) * m.num_joints <= (1 << 16)) {
      Tensor rotations({1, 1, 9});
      rotations.at(0, 0, 0) = rotations.at(0, 0, 4) = rotations.at(0, 0, 8) = 1.f;
      body::BodyRequest request;
      request.vertices = true;
      (void)body::body_forward(m, rotations, Tensor(), Tensor(), request);
    }
    return 1;
  } catch (const wf::FormatError& e) {
    check_error_message("body", e, path);
    return 0;
  }
}

}  // namespace stacom::fuzz
