// engine/geometry/trajectory.cpp — see trajectory.h. The release's loader (docs/RELEASE_NETWORKS.md §3,
// utils/imutils.py:load_trajectory): .npy, or .npz key obj_pose else the first key; (T, 16) reshaped.
#include "engine/geometry/trajectory.h"

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include "engine/geometry/nearest_rotation.h"
#include "weights_format/npy.h"

namespace stacom::geometry {

using wf::FormatError;

namespace {

std::string frame_field(int64_t t) { return "frame " + std::to_string(t); }

std::string format_number(double x) {
  std::ostringstream ss;
  ss.precision(3);
  ss << x;
  return ss.str();
}

}  // namespace

Trajectory validate_trajectory(const double* data, int64_t frames, const std::string& source,
                               const TrajectoryLimits& limits) {
  if (frames < 1) throw FormatError(source, "shape", "the trajectory has no frames");
  Trajectory out;
  out.poses = Tensor({frames, 4, 4});
  out.given_poses = Tensor({frames, 4, 4});
  for (int64_t i = 0; i < frames * 16; ++i) out.given_poses.data()[i] = float(data[i]);
  out.valid.assign(frames, 1);
  int64_t repaired = 0, first_repaired = -1;
  double worst_repaired = 0;
  for (int64_t t = 0; t < frames; ++t) {
    const double* m = data + t * 16;  // (4, 4) row-major
    bool all_zero = true;
    for (int k = 0; k < 16; ++k) {
      if (!std::isfinite(m[k]))
        throw FormatError(source, frame_field(t),
                          "non-finite value at [" + std::to_string(k / 4) + "][" + std::to_string(k % 4) + "]");
      // The poses are stored as float32: a larger float64 would become infinite there.
      if (std::fabs(m[k]) > std::numeric_limits<float>::max())
        throw FormatError(source, frame_field(t),
                          "value " + format_number(m[k]) + " at [" + std::to_string(k / 4) + "][" +
                              std::to_string(k % 4) + "] is beyond float32's range");
      all_zero = all_zero && m[k] == 0.0;
    }
    if (all_zero) {  // the release's padding: stays zeros, marked invalid
      out.valid[t] = 0;
      continue;
    }
    const double last_row_error =
        std::max({std::fabs(m[12]), std::fabs(m[13]), std::fabs(m[14]), std::fabs(m[15] - 1.0)});
    if (last_row_error > 1e-6)
      throw FormatError(source, frame_field(t),
                        "last row must be (0, 0, 0, 1), got (" + format_number(m[12]) + ", " + format_number(m[13]) +
                            ", " + format_number(m[14]) + ", " + format_number(m[15]) + ")");
    double r[9];
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) r[i * 3 + j] = m[i * 4 + j];
    const double error = orthonormality_error(r);
    Eigen::Matrix3d rotation;
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) rotation(i, j) = r[i * 3 + j];
    if (error > limits.reject_above)
      throw FormatError(source, frame_field(t),
                        "rotation is not orthonormal: max |RᵀR − I| = " + format_number(error) + " exceeds " +
                            format_number(limits.reject_above));
    if (!(rotation.determinant() > 0))
      throw FormatError(source, frame_field(t),
                        "rotation block has determinant " + format_number(rotation.determinant()) +
                            " (a reflection, not a rotation)");
    if (error > limits.warn_above) {
      // Nearest rotation in the Frobenius norm (det > 0 was checked, and with e ≤ 0.1 the singular values
      // are near 1, so U Vᵀ is a proper rotation and needs no reflection fix).
      nearest_rotation(r, r);
      ++repaired;
      if (first_repaired < 0) first_repaired = t;
      worst_repaired = std::max(worst_repaired, error);
    }
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) out.poses.at(t, i, j) = float(r[i * 3 + j]);
      out.poses.at(t, i, 3) = float(m[i * 4 + 3]);
    }
    out.poses.at(t, 3, 3) = 1.0f;  // the rest of the last row stays exactly 0
  }
  if (std::find(out.valid.begin(), out.valid.end(), uint8_t(1)) == out.valid.end())
    throw FormatError(source, "frames", "every frame is all zeros (padding only)");
  if (repaired > 0)
    out.warnings.push_back(source + ": re-orthonormalised the rotation of " + std::to_string(repaired) + " of " +
                           std::to_string(frames) + " frames (first: frame " + std::to_string(first_repaired) +
                           "; worst max |RᵀR − I| = " + format_number(worst_repaired) + " > " +
                           format_number(limits.warn_above) +
                           "; the networks read the matrices as given, as the "
                           "release's do)");
  return out;
}

Trajectory load_trajectory(const std::string& path, const std::string& key, const TrajectoryLimits& limits) {
  std::string ext;
  if (const size_t dot = path.find_last_of('.'); dot != std::string::npos) ext = path.substr(dot + 1);
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  wf::NpyArray array;
  std::string source = path;
  if (ext == "npz") {
    const wf::NpzReader archive(path);
    std::string chosen = key;
    if (chosen.empty()) {
      const std::vector<std::string> keys = archive.keys();
      if (keys.empty()) throw FormatError(path, "keys", "the archive is empty");
      chosen = archive.has("obj_pose") ? "obj_pose" : keys.front();
    }
    array = archive.read(chosen);  // FormatError "missing key" when absent
    source = path + ":" + chosen;
  } else if (ext == "npy") {
    array = wf::read_npy(path);
  } else {
    throw FormatError(path, "extension", "expected .npy or .npz, got '." + ext + "'");
  }
  if (array.dtype != wf::DType::f32 && array.dtype != wf::DType::f64)
    throw FormatError(source, "dtype", std::string("expected float32 or float64, got ") + wf::dtype_name(array.dtype));
  const bool shape_ok = (array.shape.size() == 3 && array.shape[1] == 4 && array.shape[2] == 4) ||
                        (array.shape.size() == 2 && array.shape[1] == 16);
  if (!shape_ok) throw FormatError(source, "shape", "expected (T, 4, 4) or (T, 16), got " + array.shape_str());
  const std::vector<double> values = array.to_float64();
  Trajectory out = validate_trajectory(values.data(), array.shape[0], source, limits);
  return out;
}

Trajectory trajectory_window(const Trajectory& trajectory, int64_t begin, int64_t length) {
  const int64_t frames = trajectory.frames();
  if (length < 1) throw std::invalid_argument("trajectory_window: length must be ≥ 1");
  if (begin < 0 || begin >= frames)
    throw std::invalid_argument("trajectory_window: begin " + std::to_string(begin) + " outside [0, " +
                                std::to_string(frames) + ")");
  Trajectory out;
  out.poses = Tensor({length, 4, 4});  // zeros: the release's padding
  out.given_poses = Tensor({length, 4, 4});
  out.valid.assign(length, 0);
  out.warnings = trajectory.warnings;
  const Tensor& given = trajectory.given_poses.empty() ? trajectory.poses : trajectory.given_poses;
  const int64_t copied = std::min(length, frames - begin);
  for (int64_t t = 0; t < copied; ++t) {
    for (int i = 0; i < 4; ++i)
      for (int j = 0; j < 4; ++j) {
        out.poses.at(t, i, j) = trajectory.poses.at(begin + t, i, j);
        out.given_poses.at(t, i, j) = given.at(begin + t, i, j);
      }
    out.valid[t] = trajectory.valid[begin + t];
  }
  return out;
}

Trajectory pad_trajectory(const Trajectory& trajectory, int64_t length) {
  if (trajectory.frames() > length)
    throw std::invalid_argument("pad_trajectory: " + std::to_string(trajectory.frames()) + " frames exceed " +
                                std::to_string(length) + " (take windows with trajectory_window)");
  return trajectory_window(trajectory, 0, length);
}

}  // namespace stacom::geometry
