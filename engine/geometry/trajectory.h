// engine/geometry/trajectory.h — object trajectories: T world-from-object 4×4 poses, loaded,
// validated and repaired as docs/ARCHITECTURE.md §3 requires, and padded to the networks' 128-frame windows.
//
// Checks per frame: finite; last row (0, 0, 0, 1) within 1e-6 (then set exactly); rotation block with
// orthonormality error e = max |RᵀR − I| and det R > 0. e > 0.1, or det ≤ 0: rejected (a clear error
// naming the frame). 1e-4 < e ≤ 0.1: replaced by the nearest rotation (polar factor of the SVD) with
// one warning for the whole file. A frame of sixteen zeros is the release's padding: it is marked
// invalid, kept as zeros and exempt from the checks. The matrices as given are kept beside the repaired
// ones: the networks read those, as the release's do (it never repairs a pose).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "engine/geometry/nearest_rotation.h"  // orthonormality_error
#include "kernels/tensor.h"

namespace stacom::geometry {

struct Trajectory {
  Tensor poses;                       // (T, 4, 4) float32, row-major world-from-object, validated and repaired
  Tensor given_poses;                 // (T, 4, 4) float32, the matrices exactly as given (before any repair)
  std::vector<uint8_t> valid;         // (T,) 1 for a real frame, 0 for an all-zero padding frame
  std::vector<std::string> warnings;  // one line each, naming the file
  int64_t frames() const { return poses.empty() ? 0 : poses.dim(0); }
};

struct TrajectoryLimits {
  double warn_above = 1e-4;   // re-orthonormalise (with a warning) above this error
  double reject_above = 0.1;  // reject above this error
};

// .npy: (T, 4, 4) or (T, 16), float32 or float64. .npz: the array under `key`, or when `key` is empty
// the release's choice: "obj_pose" if present, else the first key. Throws wf::FormatError.
Trajectory load_trajectory(const std::string& path, const std::string& key = "", const TrajectoryLimits& limits = {});

// The same validation on poses already in memory: data holds frames·16 values, row-major 4×4 each.
Trajectory validate_trajectory(const double* data, int64_t frames, const std::string& source,
                               const TrajectoryLimits& limits = {});

// The release's padding: frames [0, T) copied, frames [T, length) all zeros and invalid. T > length is
// an error here (the release trims; stacom.cpp covers long trajectories with overlapping windows, see
// trajectory_window).
Trajectory pad_trajectory(const Trajectory& trajectory, int64_t length = 128);
// Frames [begin, begin + length) as one window, padded past the end like pad_trajectory.
Trajectory trajectory_window(const Trajectory& trajectory, int64_t begin, int64_t length = 128);

}  // namespace stacom::geometry
