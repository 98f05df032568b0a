// engine/output/gltf_scene.h — writes scene.glb: the generated people as skinned, animated meshes and the
// object animated along its trajectory, as one binary glTF 2.0 file (Y up, metres, 30 fps).
//
// The interface is plain data, so that it does not depend on the body model or the networks: the caller
// hands over, per person, the rest-pose (bind-pose) mesh with its skinning and joint tree and, per frame,
// the local joint rotations and the root translation; and for the object its mesh in the object frame
// and its T × 4 × 4 world-from-object poses.
//
// How a person maps onto glTF (spec 2.0, §3.7.3 "Skins", §3.11 "Animations"):
//   - one node per joint, nested as the joint tree; joint j's rest translation is
//     rest_joints[j] − rest_joints[parent(j)] (the root's is rest_joints[0]), its rotation is animated;
//   - the root joint's translation is animated as rest_joints[0] + root_translation[t], so that the body's
//     world transform is SMPL-X's: G_root = [R_0 | J_0 + transl], G_j = G_parent · [R_j | J_j − J_parent];
//   - the bind pose is the rest pose with identity rotations, so inverseBindMatrix_j = translate(−J_j);
//   - the skinned mesh hangs from its own root node with no transform (the spec ignores it anyway);
//   - JOINTS_0 / WEIGHTS_0 hold the top-4 influences per vertex (top4_influences below), renormalised.
// Linear blend skinning only: pose-dependent blend shapes are not exported (viewers do not evaluate them).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "engine/output/quaternion.h"  // local_rotations from matrices or axis-angles

namespace stacom::output {

// Frames per second of every exported animation (docs/ARCHITECTURE.md §3).
inline constexpr double kSceneFps = 30.0;

// The four largest skinning influences per vertex.
struct SkinInfluences {
  std::vector<uint16_t> joints;  // joints: (V, 4), slots with zero weight hold joint 0
  std::vector<float> weights;    // weights: (V, 4), descending, summing to 1
};

// Takes the 4 largest weights of each row of a dense skinning matrix and renormalises them to sum to 1.
// Ties go to the lower joint index. Throws std::invalid_argument for a negative or non-finite weight or a
// row whose weights are all zero.
SkinInfluences top4_influences(const float* dense_weights /* (V, J) */, int64_t vertex_count, int64_t joint_count);

// One person: rest mesh, skinning, joint tree and per-frame pose.
struct SkinnedBody {
  std::string name;                      // node/mesh name in the file, e.g. "person0"
  std::vector<float> rest_vertices;      // rest_vertices: (V, 3) bind pose, world metres (shaped template)
  std::vector<uint32_t> triangles;       // triangles: (F, 3) vertex indices, counter-clockwise seen from outside
  SkinInfluences influences;             // (V, 4) joints and weights
  std::vector<int32_t> parents;          // parents: (J,) parents[0] = −1, 0 ≤ parents[j] < j otherwise
  std::vector<float> rest_joints;        // rest_joints: (J, 3) world positions in the rest pose
  std::vector<std::string> joint_names;  // joint_names: (J,) unique, non-empty
  std::vector<float> local_rotations;    // local_rotations: (T, J, 4) unit quaternions (x, y, z, w), joint from parent
  std::vector<float> root_translation;   // root_translation: (T, 3) added to the whole body (SMPL-X transl)
};

// The carried object.
struct AnimatedObject {
  std::string name = "object";
  std::vector<float> vertices;      // vertices: (V, 3) in the object frame, metres
  std::vector<uint32_t> triangles;  // triangles: (F, 3)
  // poses: (T, 4, 4) row-major world-from-object. The rotation block is re-orthonormalised (it must be
  // within 0.1 of orthonormal); an all-zero matrix (the release's padding of short trajectories) holds the
  // previous frame's pose (the first valid one at the start).
  std::vector<float> poses;
};

struct SceneInput {
  std::vector<SkinnedBody> people;       // P people, coloured person_colour(p)
  AnimatedObject object;                 // coloured kObjectColour
  int64_t frames = 0;                    // T ≥ 1, shared by the people and the object
  std::string generator = "stacom.cpp";  // asset.generator
};

// Checks the input (sizes, index ranges, joint tree order, finiteness, unit quaternions) and builds the
// GLB bytes. Throws std::invalid_argument naming the person/object, the field and the expectation.
std::vector<uint8_t> build_scene_glb(const SceneInput& scene);
// build_scene_glb, written atomically (temporary name + rename). Throws std::runtime_error on I/O failure.
void write_scene_glb(const std::string& path, const SceneInput& scene);

}  // namespace stacom::output
