// engine/pipeline/object_input.cpp — the object's files and the request, validated (see object_input.h), and the
// embedded default object (engine/pipeline/default_scene.h).
#include "engine/pipeline/object_input.h"

#include <cmath>
#include <filesystem>

#include "engine/geometry/trajectory.h"
#include "engine/models/velocity_transformer.h"
#include "engine/pipeline/default_scene.h"
#include "weights_format/npy.h"

namespace stacom {

namespace fs = std::filesystem;

namespace pipeline {

Tensor read_affordance_file(const std::string& path) {
  const wf::NpzReader npz(path);
  if (!npz.has("sampled_scores")) throw wf::FormatError(path, "sampled_scores", "missing (expected (N,) scores)");
  Tensor scores = npz.read("sampled_scores").to_tensor(path, "sampled_scores");
  if (scores.ndim() != 1 || scores.dim(0) < 1)
    throw wf::FormatError(path, "sampled_scores", "expected shape (N,), got " + scores.shape().str());
  for (int64_t i = 0; i < scores.numel(); ++i)
    if (!std::isfinite(scores.data()[i]))
      throw wf::FormatError(path, "sampled_scores", "non-finite value at index " + std::to_string(i));
  return scores;
}

ContactsFile read_contacts_file(const std::string& path, int64_t frames) {
  const wf::NpzReader npz(path);
  for (const char* key : {"points", "valid"})
    if (!npz.has(key))
      throw wf::FormatError(path, key, "missing (the gt_contact.npz layout: points (T,2,2,3), valid (T,2,2))");
  ContactsFile c;
  c.points = npz.read("points").to_tensor(path, "points");
  c.valid = npz.read("valid").to_tensor(path, "valid");
  const std::string T = std::to_string(frames);
  if (c.points.shape() != Shape{frames, 2, 2, 3})
    throw wf::FormatError(
        path, "points",
        "expected (" + T + ", 2, 2, 3) for the trajectory's " + T + " frames, got " + c.points.shape().str());
  if (c.valid.shape() != Shape{frames, 2, 2})
    throw wf::FormatError(path, "valid", "expected (" + T + ", 2, 2), got " + c.valid.shape().str());
  for (int64_t i = 0; i < c.points.numel(); ++i)
    if (!std::isfinite(c.points.data()[i])) throw wf::FormatError(path, "points", "non-finite value");
  for (int64_t i = 0; i < c.valid.numel(); ++i) {
    const float v = c.valid.data()[i];
    if (!(v >= 0.f && v <= 1.f)) throw wf::FormatError(path, "valid", "values must be in [0, 1]");
  }
  return c;
}

Request resolve_request(const ObjectInput& object, const GenerateOptions& options,
                        const models::VelocityTransformer& velocity, bool have_discriminator) {
  Request r;
  if (options.samples < 1 || options.samples > 1024)
    throw InputError("--batch: expected 1..1024 samples, got " + std::to_string(options.samples));
  r.samples = options.samples;
  r.steps = options.steps > 0 ? options.steps : velocity.config().sampler.steps;
  if (r.steps < 2 || r.steps > 10000)
    throw InputError(std::string(options.steps > 0 ? "--steps" : "the motion weights' config.sampler.steps") +
                     ": expected 2..10000 Euler steps, got " + std::to_string(r.steps));
  for (float w : {options.contact_guidance, options.smooth_guidance, options.prior_guidance})
    if (!std::isfinite(w)) throw InputError("guidance weights must be finite");
  r.prior = options.prior_guidance >= 0 ? options.prior_guidance : velocity.config().sampler.prior_guidance;
  if (r.prior > 0 && !have_discriminator)
    throw InputError(std::string(options.prior_guidance >= 0 ? "--prior-guidance"
                                                             : "the motion weights' config.sampler.prior_guidance") +
                     ": discriminator guidance needs --body-disc-weights and/or --interaction-disc-weights");
  if (object.poses.ndim() != 3 || object.poses.dim(1) != 4 || object.poses.dim(2) != 4 || object.poses.dim(0) < 1)
    throw InputError("object poses: expected (T, 4, 4), got " + object.poses.shape().str());
  if (!object.given_poses.empty() && object.given_poses.shape() != object.poses.shape())
    throw InputError("object given_poses: expected " + object.poses.shape().str() + " like poses, got " +
                     object.given_poses.shape().str());
  if (object.mesh.faces.empty()) throw InputError("object mesh: no triangles");
  if (options.window_overlap < 2 || options.window_overlap > 112)
    throw InputError("--window-overlap: expected 2..112 frames, got " + std::to_string(options.window_overlap));
  return r;
}

}  // namespace pipeline

ObjectInput default_object() {
  ObjectInput o;
  o.name = "box";
  o.mesh = pipeline::make_box_mesh();
  o.poses = pipeline::lift_and_carry_trajectory();
  o.frame_valid.assign(size_t(o.poses.dim(0)), 1);
  o.notes.push_back("object: embedded default, a procedural 0.60 x 0.35 x 0.45 m box (192 triangles)");
  o.notes.push_back(
      "trajectory: embedded default lift-and-carry, 128 frames (rest, lift to 0.9 m, carry 1.6 m along +x, turn 15 "
      "deg)");
  return o;
}

namespace {

// load_object with the trajectory read from files.trajectory, or validated from `poses` (frames·16 values).
ObjectInput load_object_from(const ObjectFiles& files, const double* poses, int64_t frames) {
  if (files.mesh.empty()) throw InputError("--obj-mesh: a mesh file is needed when a trajectory is given");
  if (!poses && files.trajectory.empty())
    throw InputError("--obj-traj: a trajectory file is needed when a mesh is given");
  if (!std::isfinite(files.mesh_scale) || files.mesh_scale <= 0)
    throw InputError("--obj-scale: expected a finite number > 0, got " + std::to_string(files.mesh_scale));
  for (const std::string* p : {&files.mesh, &files.trajectory, &files.affordance, &files.contacts})
    if (!(poses && p == &files.trajectory) && !p->empty() && !fs::is_regular_file(*p))
      throw wf::FormatError(*p, "file", "does not exist or is not a file");
  ObjectInput o;
  o.name = fs::path(files.mesh).stem().string();
  geometry::LoadOptions mesh_options;
  mesh_options.scale = files.mesh_scale;
  geometry::LoadedMesh loaded = geometry::load_mesh(files.mesh, mesh_options);
  o.mesh = std::move(loaded.mesh);
  o.notes.push_back("object: " + files.mesh + " (" + std::to_string(o.mesh.vertices.size()) + " vertices, " +
                    std::to_string(o.mesh.faces.size()) + " triangles, scale " + std::to_string(files.mesh_scale) +
                    ")");
  for (auto& w : loaded.warnings) o.notes.push_back("warning: " + w);

  const std::string source = poses ? std::string("the trajectory array") : files.trajectory;
  geometry::Trajectory traj =
      poses ? geometry::validate_trajectory(poses, frames, source) : geometry::load_trajectory(files.trajectory);
  o.poses = std::move(traj.poses);
  o.given_poses = std::move(traj.given_poses);
  o.frame_valid = std::move(traj.valid);
  o.notes.push_back("trajectory: " + source + " (" + std::to_string(o.poses.dim(0)) + " frames)");
  for (auto& w : traj.warnings) o.notes.push_back("warning: " + w);

  if (!files.affordance.empty()) {
    o.affordance = pipeline::read_affordance_file(files.affordance);
    o.notes.push_back("affordance: " + files.affordance + " (" + std::to_string(o.affordance.dim(0)) + " scores)");
  }
  if (!files.contacts.empty()) {
    pipeline::ContactsFile c = pipeline::read_contacts_file(files.contacts, o.poses.dim(0));
    o.contact_points = std::move(c.points);
    o.contact_valid = std::move(c.valid);
    o.notes.push_back("contacts: " + files.contacts + " (hands [left, right])");
  }
  return o;
}

}  // namespace

ObjectInput load_object(const ObjectFiles& files) { return load_object_from(files, nullptr, 0); }

ObjectInput load_object(const ObjectFiles& files, const double* poses, int64_t frames) {
  if (!poses || frames < 1) throw InputError("trajectory array: expected (T, 4, 4) poses with T >= 1");
  return load_object_from(files, poses, frames);
}

}  // namespace stacom
