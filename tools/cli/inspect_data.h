// tools/cli/inspect_data.h — `stacom inspect FILE` for the data files around a generation (inspect.cpp does
// weights, plain .npz and .npy): object meshes, object trajectories, motion.npz, the release's gt_contact.npz
// and affordance .npz. Each inspect_* prints a summary and validates on the way; bad input throws a one-line
// error (wf::FormatError or std::runtime_error) that main.cpp turns into exit 3. Each is_* decides by
// extension and, for archives, by the keys a file holds.
#pragma once

#include <string>

namespace stacom::cli {

bool is_mesh_file(const std::string& path);        // .obj .gltf .glb
bool is_motion_npz(const std::string& path);       // an .npz with global_orient
bool is_gt_contact_npz(const std::string& path);   // points + valid, not a motion
bool is_affordance_npz(const std::string& path);   // sampled_scores
bool is_trajectory_file(const std::string& path);  // .npz with obj_pose or one (T, 4, 4) array; .npy (T, 4, 4)

void inspect_mesh(const std::string& path);
void inspect_trajectory(const std::string& path);
void inspect_motion(const std::string& path);
void inspect_gt_contact(const std::string& path);
void inspect_affordance(const std::string& path);

}  // namespace stacom::cli
