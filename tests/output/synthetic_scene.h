// tests/output/synthetic_scene.h — a small made-up carrying scene for the output writers' tests: two
// box-limbed characters (7 joints each) walking along +x on either side of a cube that moves and turns
// between them, plus an independent linear-blend-skinning reference to compare exported poses against.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "engine/output/gltf_scene.h"

namespace stacom::test {

struct SyntheticScene {
  output::SceneInput scene;
  std::vector<std::vector<float>> dense_weights;  // per person: (V, J), some rows with 5 non-zero weights
};

// T frames; the people stand at object.x ∓ 0.7 and everything advances 1.5 m along +x over the sequence.
SyntheticScene make_synthetic_scene(int64_t frames);

// 3×3 row-major rotation of a unit quaternion (x, y, z, w).
std::array<double, 9> matrix_from_quaternion(const float* q);

// World vertices (V, 3) of a body at frame t by SMPL-X-style forward kinematics and linear blend skinning
// with the body's (top-4) influences: G_root = [R_0 | J_0 + transl], G_j = G_parent·[R_j | J_j − J_parent],
// v' = Σ_k w_k·(R^g_k (v − J_k) + t^g_k). Written from the conventions, independently of the glb writer.
std::vector<float> skin_body(const output::SkinnedBody& body, int64_t t);
// World joint positions (J, 3) at frame t.
std::vector<float> body_joints(const output::SkinnedBody& body, int64_t t);
// Object vertices (V, 3) in the world at frame t: poses[t] applied to vertices.
std::vector<float> object_world_vertices(const output::AnimatedObject& object, int64_t t);

}  // namespace stacom::test
