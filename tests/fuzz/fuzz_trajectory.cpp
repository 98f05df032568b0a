// tests/fuzz/fuzz_trajectory.cpp — fuzz entry point of the trajectory reader: the bytes are loaded both as a
// .npy and as a .npz (load_trajectory chooses the reader by the extension), and an accepted trajectory is
// checked against what trajectory.h promises and windowed as the pipeline does.
#include <cmath>
#include <string>

#include "engine/geometry/trajectory.h"
#include "tests/fuzz/fuzz_support.h"
#include "tests/fuzz/fuzz_targets.h"
#include "weights_format/npy.h"

namespace stacom::fuzz {

namespace {

void check_trajectory(const geometry::Trajectory& t) {
  const char* target = "trajectory";
  const int64_t T = t.frames();
  if (T < 1) invariant_failed(target, "a trajectory without frames was accepted");
  if (t.poses.shape() != Shape{T, 4, 4} || t.given_poses.shape() != Shape{T, 4, 4} || int64_t(t.valid.size()) != T)
    invariant_failed(target, "poses " + t.poses.shape().str() + ", given " + t.given_poses.shape().str() + ", valid " +
                                 std::to_string(t.valid.size()));
  bool any_valid = false;
  for (int64_t f = 0; f < T; ++f) {
    if (!t.valid[f]) continue;
    any_valid = true;
    double r[9];
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) r[i * 3 + j] = t.poses.at(f, i, j);
    // Accepted as is below 1e-4, else replaced by the nearest rotation; the float32 storage adds ~1e-7.
    if (!(geometry::orthonormality_error(r) < 2e-4))
      invariant_failed(target, "frame " + std::to_string(f) + " is not a rotation");
    for (int k = 0; k < 16; ++k)
      if (!std::isfinite(t.poses.at(f, k / 4, k % 4))) invariant_failed(target, "non-finite pose accepted");
    if (t.poses.at(f, 3, 0) != 0 || t.poses.at(f, 3, 1) != 0 || t.poses.at(f, 3, 2) != 0 || t.poses.at(f, 3, 3) != 1)
      invariant_failed(target, "frame " + std::to_string(f) + ": last row is not (0, 0, 0, 1)");
  }
  if (!any_valid) invariant_failed(target, "a trajectory of padding only was accepted");
  (void)geometry::trajectory_window(t, T - 1, 128);
}

}  // namespace

int run_trajectory_input(const uint8_t* data, size_t size) {
  int accepted = 0;
  for (const char* name : {"fuzz.npy", "fuzz.npz"}) {
    const std::string path = write_scratch(name, data, size);
    try {
      check_trajectory(geometry::load_trajectory(path));
      accepted = 1;
    } catch (const wf::FormatError& e) {
      check_error_message("trajectory", e, path);
    }
  }
  return accepted;
}

}  // namespace stacom::fuzz
