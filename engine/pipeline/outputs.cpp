// engine/pipeline/outputs.cpp — the three output files of a generation (motion.npz, scene.glb, preview.png)
// from the decoded arrays, written all or nothing: each is completed inside a staging folder in the output
// folder, then the three are renamed into place; a failure removes the staging folder and whatever was renamed.
// scene.glb and preview.png show the first sample of a batch (motion.npz holds all of them).
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <system_error>

#include "engine/body/synthetic_body.h"
#include "engine/features/motion_layout.h"
#include "engine/output/gltf_scene.h"
#include "engine/output/motion_npz.h"
#include "engine/output/palette.h"
#include "engine/output/preview.h"
#include "engine/pipeline/pipeline.h"

namespace stacom::pipeline {

namespace fs = std::filesystem;

namespace {

using features::kPersons;
constexpr int64_t kPredictedJoints = body::kSmplxBodyJoints;  // 22: the rest take the body's default rotations

// The body's rest mesh and joints for one person's mean betas (betas (10,)): v_template + shapedirs·β.
void shaped_rest(const body::BodyModel& body, const float* betas, std::vector<float>& vertices,
                 std::vector<float>& joints) {
  const int B = std::min(body.num_betas, int(output::kMotionBetas));
  vertices = body.v_template;
  for (size_t i = 0; i < vertices.size(); ++i)
    for (int b = 0; b < B; ++b) vertices[i] += body.shapedirs[i * size_t(body.num_betas) + size_t(b)] * betas[b];
  joints = body.j_template;
  for (size_t i = 0; i < joints.size(); ++i)
    for (int b = 0; b < B; ++b) joints[i] += body.j_shapedirs[i * size_t(body.num_betas) + size_t(b)] * betas[b];
}

// (T, J, 9) local rotations of every body joint: the predicted 22, then the body's defaults (BodyModel::default_rotations).
std::vector<float> all_joint_rotations(const body::BodyModel& body, const Generation& g, int64_t person) {
  const int64_t T = g.motion.frames, J = body.num_joints;
  std::vector<float> r(size_t(T * J * 9));
  for (int64_t t = 0; t < T; ++t)
    for (int64_t j = 0; j < J; ++j) {
      const float* src = j < kPredictedJoints ? &g.rotations[size_t(((person * T + t) * kPredictedJoints + j) * 9)]
                                              : &body.default_rotations[size_t(j * 9)];
      std::copy(src, src + 9, r.begin() + (t * J + j) * 9);
    }
  return r;
}

std::vector<uint32_t> triangles_of(const std::vector<int32_t>& faces) { return {faces.begin(), faces.end()}; }

output::SceneInput build_scene(const body::BodyModel& body, const Generation& g, const ObjectInput& object) {
  output::SceneInput scene;
  scene.frames = g.motion.frames;
  const int64_t T = g.motion.frames, J = body.num_joints;
  const output::SkinInfluences influences = output::top4_influences(body.weights.data(), body.num_vertices, J);
  for (int64_t p = 0; p < kPersons; ++p) {  // sample 0: persons p = 0, 1
    output::SkinnedBody b;
    b.name = "person" + std::to_string(p);
    shaped_rest(body, &g.motion.betas[size_t(p * output::kMotionBetas)], b.rest_vertices, b.rest_joints);
    b.triangles = triangles_of(body.faces);
    b.influences = influences;
    b.parents = body.parents;
    for (int64_t j = 0; j < J; ++j)
      b.joint_names.push_back(J == body::kSmplxJoints ? body::kSmplxJointNames[j] : "joint" + std::to_string(j));
    b.local_rotations = output::quaternions_from_matrices(all_joint_rotations(body, g, p).data(), T * J);
    b.root_translation.assign(g.motion.transl.begin() + p * T * 3, g.motion.transl.begin() + (p + 1) * T * 3);
    scene.people.push_back(std::move(b));
  }
  scene.object.name = object.name.empty() ? "object" : object.name;
  for (const auto& v : object.mesh.vertices)
    for (int c = 0; c < 3; ++c) scene.object.vertices.push_back(float(v[c]));
  for (const auto& f : object.mesh.faces)
    for (int c = 0; c < 3; ++c) scene.object.triangles.push_back(uint32_t(f[size_t(c)]));
  scene.object.poses = g.motion.object_poses;
  return scene;
}

std::vector<output::PreviewPanel> build_panels(const body::BodyModel& body, const Generation& g,
                                               const ObjectInput& object) {
  const int64_t T = g.motion.frames, J = kPredictedJoints;
  const std::vector<int64_t> frames = output::preview_key_frames(std::max<int64_t>(g.real_frames, 1));
  const int64_t N = int64_t(frames.size()) * kPersons;
  Tensor rot({N, J, 9}), betas({N, int64_t(output::kMotionBetas)}), transl({N, 3});  // one body per (panel, person)
  for (size_t k = 0; k < frames.size(); ++k)
    for (int64_t p = 0; p < kPersons; ++p) {
      const int64_t n = int64_t(k) * kPersons + p, t = frames[k];
      std::copy_n(&g.rotations[size_t((p * T + t) * J * 9)], J * 9, rot.data() + n * J * 9);
      std::copy_n(&g.motion.betas[size_t(p * output::kMotionBetas)], output::kMotionBetas,
                  betas.data() + n * output::kMotionBetas);
      std::copy_n(&g.motion.transl[size_t((p * T + t) * 3)], 3, transl.data() + n * 3);
    }
  body::BodyRequest request;
  request.vertices = true;
  const body::BodyOutputs posed = body::body_forward(body, rot, betas, transl, request);  // vertices (N, V, 3)
  const std::vector<uint32_t> body_triangles = triangles_of(body.faces);
  std::vector<uint32_t> object_triangles;
  for (const auto& f : object.mesh.faces)
    for (int c = 0; c < 3; ++c) object_triangles.push_back(uint32_t(f[size_t(c)]));
  std::vector<output::PreviewPanel> panels;
  for (size_t k = 0; k < frames.size(); ++k) {
    output::PreviewPanel panel;
    panel.frame = frames[k];
    for (int64_t p = 0; p < kPersons; ++p) {
      const float* v = posed.vertices.data() + (int64_t(k) * kPersons + p) * body.num_vertices * 3;
      panel.meshes.push_back(
          {std::vector<float>(v, v + body.num_vertices * 3), body_triangles, output::person_colour(int(p))});
    }
    const float* m = &g.motion.object_poses[size_t(frames[k] * 16)];  // world-from-object, row-major
    std::vector<float> world;
    for (const auto& q : object.mesh.vertices)
      for (int r = 0; r < 3; ++r)
        world.push_back(float(m[r * 4] * q.x + m[r * 4 + 1] * q.y + m[r * 4 + 2] * q.z + m[r * 4 + 3]));
    panel.meshes.push_back({std::move(world), object_triangles, output::kObjectColour});
    panels.push_back(std::move(panel));
  }
  return panels;
}

}  // namespace

void write_generation_preview(const body::BodyModel& body, const Generation& g, const ObjectInput& object,
                              const std::string& path, double azimuth_degrees) {
  output::PreviewOptions options;
  options.azimuth_degrees = azimuth_degrees;
  output::write_preview_png(path, build_panels(body, g, object), options);
}

void write_generation_outputs(const body::BodyModel& body, const Generation& g, const ObjectInput& object,
                              const std::string& folder) {
  // Build everything in memory first: a bad array is a bug (std::invalid_argument, not an output error).
  const output::SceneInput scene = build_scene(body, g, object);
  const std::vector<output::PreviewPanel> panels = build_panels(body, g, object);
  output::check_motion(g.motion);

  const char* const names[] = {"motion.npz", "scene.glb", "preview.png"};
  std::error_code ec;
  fs::create_directories(folder, ec);
  if (ec || !fs::is_directory(folder))
    throw OutputError(folder + ": cannot create the output folder" + (ec ? ": " + ec.message() : std::string()));
  const fs::path staging = fs::path(folder) / (".stacom-partial-" + std::to_string(::getpid()));
  std::vector<fs::path> placed;
  try {
    fs::create_directories(staging);
    output::write_motion_npz((staging / names[0]).string(), g.motion);
    output::write_scene_glb((staging / names[1]).string(), scene);
    output::write_preview_png((staging / names[2]).string(), panels);
    for (const char* name : names) {
      fs::rename(staging / name, fs::path(folder) / name);
      placed.push_back(fs::path(folder) / name);
    }
    fs::remove(staging);
  } catch (const std::invalid_argument&) {
    fs::remove_all(staging, ec);
    throw;
  } catch (const std::exception& ex) {
    fs::remove_all(staging, ec);
    for (const fs::path& p : placed) fs::remove(p, ec);
    throw OutputError(folder + ": cannot write the outputs: " + ex.what());
  }
}

}  // namespace stacom::pipeline
