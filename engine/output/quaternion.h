// engine/output/quaternion.h — unit quaternions (x, y, z, w), w ≥ 0, from rotation matrices and axis-angles,
// for the exported animations (gltf_scene.h), whose rotations glTF stores as quaternions.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

namespace stacom::output {

// From a row-major 3×3 rotation (float or double; computed in double either way) or an axis-angle (3,).
std::array<float, 4> quaternion_from_matrix(const float* rotation /* (3, 3) row-major */);
std::array<float, 4> quaternion_from_matrix(const double* rotation /* (3, 3) row-major */);
std::array<float, 4> quaternion_from_axis_angle(const float* axis_angle /* (3,) */);
// Converts (N, 3, 3) matrices or (N, 3) axis-angles into (N, 4) quaternions, e.g. N = T·J.
std::vector<float> quaternions_from_matrices(const float* rotations, int64_t count);
std::vector<float> quaternions_from_axis_angles(const float* axis_angles, int64_t count);

// Makes consecutive quaternions of one track lie in the same hemisphere, so that the viewer's slerp
// between keys takes the short way round. track: (T, 4).
void make_track_continuous(std::vector<float>& track);

}  // namespace stacom::output
