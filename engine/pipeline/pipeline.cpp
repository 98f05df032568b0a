// engine/pipeline/pipeline.cpp — the generation pipeline behind engine/stacom.h (DESIGN.md §1): load the
// models once; per call, window the trajectory, sample the object's surface, compute its BPS features and
// affordance, regress (or take) the hand contacts, condition the velocity network, run the guided flow sampler
// and decode the result into SMPL-X parameters and joints.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <optional>

#include <nlohmann/json.hpp>

#include "engine/body/rotations.h"
#include "engine/body/synthetic_body.h"
#include "engine/features/features.h"
#include "engine/geometry/bps.h"
#include "engine/geometry/sampling.h"
#include "engine/geometry/trajectory.h"
#include "engine/models/contact_regressor.h"
#include "engine/models/discriminators.h"
#include "engine/models/model_zoo.h"
#include "engine/models/velocity_transformer.h"
#include "engine/pipeline/default_scene.h"
#include "engine/pipeline/pipeline.h"
#include "engine/random.h"
#include "engine/sampling/inject_dump.h"
#include "engine/sampling/sampler.h"
#include "engine/sampling/velocity_vjp.h"
#include "engine/version.h"
#include "weights_format/manifest.h"
#include "weights_format/npy.h"

namespace stacom {

namespace fs = std::filesystem;
using features::kFeatureDim;
using features::kWindowFrames;

namespace {

// A tensor's shape must be `expected`; `what` names the file and field for the message.
void require_shape(const Tensor& t, const Shape& expected, const std::string& what) {
  if (t.shape() != expected)
    throw InputError(what + ": expected shape " + expected.str() + ", got " + t.shape().str());
}

void require_finite(const Tensor& t, const std::string& what) {
  for (int64_t i = 0; i < t.numel(); ++i)
    if (!std::isfinite(t.data()[i])) throw InputError(what + ": non-finite value at flat index " + std::to_string(i));
}

// The BPS basis a weights file carries (manifest "bps": {"basis": name}), or nullopt.
std::optional<Tensor> manifest_bps_basis(const wf::WeightsFile& file) {
  const nlohmann::json& bps = file.manifest().bps;
  if (!bps.is_object() || !bps.contains("basis") || !bps["basis"].is_string()) return std::nullopt;
  Tensor basis = file.load(bps["basis"].get<std::string>());
  if (basis.ndim() != 2 || basis.dim(1) != 3)
    throw wf::FormatError(file.path(), bps["basis"].get<std::string>(), "BPS basis must be (N, 3), got " + basis.shape().str());
  require_finite(basis, file.path() + ": " + bps["basis"].get<std::string>());
  return basis;
}

// A manifest's "provenance" as recorded in motion.npz: the object, or {} when the manifest has none.
nlohmann::json provenance_of(const nlohmann::json& provenance) {
  return provenance.is_object() ? provenance : nlohmann::json::object();
}

bool trained(const nlohmann::json& provenance) {
  const auto it = provenance.find("trained");
  return !(it != provenance.end() && it->is_boolean() && !it->get<bool>());
}

// (T, ...) per-frame array → window frames [0, L): copied, zero beyond the source.
Tensor window_frames(const Tensor& source, int64_t length) {
  Shape shape = source.shape();
  shape[0] = length;
  Tensor w(shape);
  const int64_t per = source.numel() / std::max<int64_t>(source.dim(0), 1);
  const int64_t copy = std::min(source.dim(0), length);
  std::copy(source.data(), source.data() + copy * per, w.data());
  return w;
}

}  // namespace

// ---------------------------------------------------------------------------------------------------------
// Inputs
// ---------------------------------------------------------------------------------------------------------
ObjectInput default_object() {
  ObjectInput o;
  o.name = "box";
  o.mesh = pipeline::make_box_mesh();
  o.poses = pipeline::lift_and_carry_trajectory();
  o.frame_valid.assign(size_t(o.poses.dim(0)), 1);
  o.notes.push_back("object: embedded default, a procedural 0.60 x 0.35 x 0.45 m box (192 triangles)");
  o.notes.push_back("trajectory: embedded default lift-and-carry, 128 frames (rest, lift to 0.9 m, carry 1.6 m along +x, turn 15 deg)");
  return o;
}

ObjectInput load_object(const ObjectFiles& files) {
  if (files.mesh.empty()) throw InputError("--obj-mesh: a mesh file is needed when a trajectory is given");
  if (files.trajectory.empty()) throw InputError("--obj-traj: a trajectory file is needed when a mesh is given");
  if (!std::isfinite(files.mesh_scale) || files.mesh_scale <= 0)
    throw InputError("--obj-scale: expected a finite number > 0, got " + std::to_string(files.mesh_scale));
  for (const std::string* p : {&files.mesh, &files.trajectory, &files.affordance, &files.contacts})
    if (!p->empty() && !fs::is_regular_file(*p)) throw wf::FormatError(*p, "file", "does not exist or is not a file");
  ObjectInput o;
  o.name = fs::path(files.mesh).stem().string();
  geometry::LoadOptions mesh_options;
  mesh_options.scale = files.mesh_scale;
  geometry::LoadedMesh loaded = geometry::load_mesh(files.mesh, mesh_options);
  o.mesh = std::move(loaded.mesh);
  o.notes.push_back("object: " + files.mesh + " (" + std::to_string(o.mesh.vertices.size()) + " vertices, " +
                    std::to_string(o.mesh.faces.size()) + " triangles, scale " + std::to_string(files.mesh_scale) + ")");
  for (auto& w : loaded.warnings) o.notes.push_back("warning: " + w);

  geometry::Trajectory traj = geometry::load_trajectory(files.trajectory);
  o.poses = std::move(traj.poses);
  o.given_poses = std::move(traj.given_poses);
  o.frame_valid = std::move(traj.valid);
  o.notes.push_back("trajectory: " + files.trajectory + " (" + std::to_string(o.poses.dim(0)) + " frames)");
  for (auto& w : traj.warnings) o.notes.push_back("warning: " + w);
  const int64_t T = o.poses.dim(0);

  if (!files.affordance.empty()) {
    const wf::NpzReader npz(files.affordance);
    if (!npz.has("sampled_scores")) throw wf::FormatError(files.affordance, "sampled_scores", "missing (expected (N,) scores)");
    o.affordance = npz.read("sampled_scores").to_tensor(files.affordance, "sampled_scores");
    if (o.affordance.ndim() != 1 || o.affordance.dim(0) < 1)
      throw wf::FormatError(files.affordance, "sampled_scores", "expected shape (N,), got " + o.affordance.shape().str());
    for (int64_t i = 0; i < o.affordance.numel(); ++i)
      if (!std::isfinite(o.affordance.data()[i]))
        throw wf::FormatError(files.affordance, "sampled_scores", "non-finite value at index " + std::to_string(i));
    o.notes.push_back("affordance: " + files.affordance + " (" + std::to_string(o.affordance.dim(0)) + " scores)");
  }
  if (!files.contacts.empty()) {
    const wf::NpzReader npz(files.contacts);
    for (const char* key : {"points", "valid"})
      if (!npz.has(key)) throw wf::FormatError(files.contacts, key, "missing (the gt_contact.npz layout: points (T,2,2,3), valid (T,2,2))");
    o.contact_points = npz.read("points").to_tensor(files.contacts, "points");
    o.contact_valid = npz.read("valid").to_tensor(files.contacts, "valid");
    if (o.contact_points.shape() != Shape{T, 2, 2, 3})
      throw wf::FormatError(files.contacts, "points", "expected (" + std::to_string(T) + ", 2, 2, 3) for the trajectory's " +
                                                          std::to_string(T) + " frames, got " + o.contact_points.shape().str());
    if (o.contact_valid.shape() != Shape{T, 2, 2})
      throw wf::FormatError(files.contacts, "valid", "expected (" + std::to_string(T) + ", 2, 2), got " + o.contact_valid.shape().str());
    for (int64_t i = 0; i < o.contact_points.numel(); ++i)
      if (!std::isfinite(o.contact_points.data()[i])) throw wf::FormatError(files.contacts, "points", "non-finite value");
    for (int64_t i = 0; i < o.contact_valid.numel(); ++i) {
      const float v = o.contact_valid.data()[i];
      if (!(v >= 0.f && v <= 1.f)) throw wf::FormatError(files.contacts, "valid", "values must be in [0, 1]");
    }
    o.notes.push_back("contacts: " + files.contacts + " (hands [left, right])");
  }
  return o;
}

// ---------------------------------------------------------------------------------------------------------
// The engine
// ---------------------------------------------------------------------------------------------------------
struct Engine::Impl {
  std::optional<models::VelocityTransformer> velocity;
  std::optional<models::ContactRegressor> contact;
  std::optional<models::AMPDiscriminator> body_disc;
  std::optional<models::InteractionAMPDiscriminator> interaction_disc;
  Tensor motion_basis, contact_basis;  // (1024, 3) each
  std::unique_ptr<body::BodyModel> owned_body;
  std::unique_ptr<body::KeypointPlan> owned_halpe;
  const body::BodyModel* body = nullptr;
  const body::KeypointPlan* halpe = nullptr;
  std::optional<body::AppliedModuleState> body_state;  // the motion weights' smpl.model.* made the body's defaults
  nlohmann::json motion_provenance, contact_provenance;  // the manifests' provenance objects
  bool untrained = false;
  std::vector<std::string> description;
};

namespace {

// One network (velocity transformer or contact regressor) from `path`, or, when `path` is empty, its seeded
// random full-size default; records the provenance, the BPS basis the file carries and a description line.
template <class Model, class MakeDefault>
void load_network(const std::string& path, const char* label, std::optional<Model>& model, Tensor& basis,
                  nlohmann::json& provenance, bool& untrained, std::vector<std::string>& description,
                  MakeDefault make_default) {
  if (path.empty()) {
    model.emplace(make_default());
    provenance = {{"source", "random test weights"}, {"generator", "stacom test-weight hash (DESIGN.md §4)"},
                  {"seed", pipeline::kDefaultWeightsSeed}, {"trained", false}};
    untrained = true;
    description.push_back(std::string(label) + " weights: embedded default = seeded RANDOM full-size weights (not a trained model)");
    return;
  }
  const wf::WeightsFile file = wf::WeightsFile::open(path);
  model.emplace(Model::load(file));
  if (auto b = manifest_bps_basis(file)) basis = *b;
  provenance = provenance_of(file.manifest().provenance);
  const bool is_trained = trained(file.manifest().provenance);
  untrained = untrained || !is_trained;
  description.push_back(std::string(label) + " weights: " + path + " (" + file.manifest().architecture + ")" +
                          (is_trained ? "" : ": seeded RANDOM test weights, not a trained model"));
}

// What a converted release checkpoint carries of its SMPL-X module (smpl.model.*): the parameters that its
// guidance's body takes for what the caller does not give, with the buffers they need (body/body_model.h
// SmplxModuleState), and the template of the body it was trained with (the other buffers, shapedirs,
// posedirs, J_regressor, lbs_weights, are not compared). Both empty for weights without them.
struct CheckpointBody {
  body::SmplxModuleState state;
  Tensor v_template;  // (V, 3) or empty
};
CheckpointBody checkpoint_body_of(const std::string& motion_weights) {
  CheckpointBody cb;
  if (motion_weights.empty()) return cb;
  const wf::WeightsFile file = wf::WeightsFile::open(motion_weights);
  // smpl.model.<name>, flattened, if the weights have it and shape_ok accepts its shape (smplx's parameters have a
  // batch of one, (1, n); its buffers have no batch dimension).
  const auto read = [&](const char* name, const std::function<bool(const Tensor&)>& shape_ok, const char* expected,
                        std::vector<float>& out) {
    const std::string key = std::string("smpl.model.") + name;
    if (!file.has(key)) return;
    const Tensor t = file.load(key).contiguous();
    if (!shape_ok(t)) throw wf::FormatError(motion_weights, key, std::string("expected ") + expected + ", got " + t.shape().str());
    for (int64_t i = 0; i < t.numel(); ++i)
      if (!std::isfinite(t.data()[i])) throw wf::FormatError(motion_weights, key, "holds a NaN or an infinity");
    out.assign(t.data(), t.data() + t.numel());
  };
  const auto one_row = [](int64_t max_n) {  // (n,) or (1, n) with 1 ≤ n ≤ max_n
    return [max_n](const Tensor& t) {
      const int64_t n = t.numel();
      return n >= 1 && n <= max_n && (t.ndim() == 1 || (t.ndim() == 2 && t.dim(0) == 1));
    };
  };
  const auto rows_of_45 = [](const Tensor& t) { return t.ndim() == 2 && t.dim(1) == 45 && t.dim(0) >= 1 && t.dim(0) <= 45; };
  const auto pose_mean = [](const Tensor& t) { return t.ndim() == 1 && t.dim(0) == 165; };
  const auto dirs = [](const Tensor& t) { return t.ndim() == 3 && t.dim(1) == 3; };
  body::SmplxModuleState& st = cb.state;
  read("left_hand_pose", one_row(45), "(1, n ≤ 45)", st.left_hand_pose);
  read("right_hand_pose", one_row(45), "(1, n ≤ 45)", st.right_hand_pose);
  read("left_hand_components", rows_of_45, "(n, 45)", st.left_hand_components);
  read("right_hand_components", rows_of_45, "(n, 45)", st.right_hand_components);
  read("pose_mean", pose_mean, "(165,)", st.pose_mean);
  for (auto [name, out] : {std::pair{"jaw_pose", &st.jaw_pose}, std::pair{"leye_pose", &st.leye_pose},
                           std::pair{"reye_pose", &st.reye_pose}})
    read(name, one_row(3), "(1, 3)", *out);
  read("expression", one_row(100), "(1, E)", st.expression);
  read("expr_dirs", dirs, "(V, 3, E)", st.expr_dirs);
  if (file.has("smpl.model.v_template")) {
    cb.v_template = file.load("smpl.model.v_template").contiguous();
    if (cb.v_template.ndim() != 2 || cb.v_template.dim(1) != 3)
      throw wf::FormatError(motion_weights, "smpl.model.v_template", "expected (V, 3), got " + cb.v_template.shape().str());
  }
  return cb;
}

// A warning line when the body in use is not the one the checkpoint was trained with (the release's guidance
// evaluates the checkpoint's), empty otherwise.
std::string body_mismatch_warning(const Tensor& checkpoint_template, const body::BodyModel& body) {
  if (checkpoint_template.empty()) return "";
  const int64_t V = checkpoint_template.dim(0);
  if (V != body.num_vertices)
    return "warning: the motion weights were trained with an SMPL-X body of " + std::to_string(V) +
           " vertices (smpl.model.v_template), the body in use has " + std::to_string(body.num_vertices) +
           ": guidance and outputs are not the release's (--body-model the same SMPL-X file)";
  double worst = 0;
  for (int64_t i = 0; i < checkpoint_template.numel(); ++i)
    worst = std::max(worst, double(std::fabs(checkpoint_template.data()[i] - body.v_template[size_t(i)])));
  if (worst <= 1e-5) return "";
  char line[256];
  std::snprintf(line, sizeof line,
                "warning: the body in use differs from the SMPL-X body the motion weights carry (max |v_template - "
                "smpl.model.v_template| = %.3g m; only the templates are compared): the release's guidance evaluates "
                "the latter",
                worst);
  return line;
}

}  // namespace

Engine::Engine(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Engine::Engine(Engine&&) noexcept = default;
Engine& Engine::operator=(Engine&&) noexcept = default;
Engine::~Engine() = default;
const std::vector<std::string>& Engine::description() const { return impl_->description; }

Engine Engine::load(const EngineOptions& options) {
  auto impl = std::make_unique<Impl>();
  Impl& e = *impl;
  for (const std::string* p : {&options.motion_weights, &options.contact_weights, &options.body_model,
                               &options.halpe_regressor, &options.body_disc_weights, &options.interaction_disc_weights})
    if (!p->empty() && !fs::exists(*p)) throw wf::FormatError(*p, "file", "does not exist");

  load_network(options.motion_weights, "motion", e.velocity, e.motion_basis, e.motion_provenance, e.untrained,
               e.description, [] {
    return models::make_test_velocity(models::VelocityConfig::full(), pipeline::kDefaultWeightsSeed);
  });
  load_network(options.contact_weights, "contact", e.contact, e.contact_basis, e.contact_provenance, e.untrained,
               e.description, [] {
    return models::make_test_contact(models::ContactConfig::full(), pipeline::kDefaultWeightsSeed);
  });
  if (!options.body_disc_weights.empty()) {
    e.body_disc.emplace(models::AMPDiscriminator::load(options.body_disc_weights));
    e.description.push_back("body discriminator: " + options.body_disc_weights);
  }
  if (!options.interaction_disc_weights.empty()) {
    e.interaction_disc.emplace(models::InteractionAMPDiscriminator::load(options.interaction_disc_weights));
    e.description.push_back("interaction discriminator: " + options.interaction_disc_weights);
  }
  // A basis the weights do not carry: ours, uniform in the unit ball (geometry/bps.h; not numpy's basis).
  for (auto [basis, dim] : {std::pair{&e.motion_basis, e.velocity->config().bps_dim},
                            std::pair{&e.contact_basis, e.contact->config().bps_dim}}) {
    if (basis->empty()) {
      Rng rng(pipeline::kBpsBasisSeed);
      *basis = geometry::generate_bps_basis(dim, rng);
    } else if (basis->dim(0) != dim) {
      throw wf::FormatError("weights", "bps_basis", "has " + std::to_string(basis->dim(0)) + " points, the network expects " +
                                                        std::to_string(dim));
    }
  }

  if (options.body_model.empty()) {
    e.body = &body::default_body_model();
    e.halpe = &body::default_halpe_plan();
    e.description.push_back("body model: the synthetic stand-in (not SMPL-X; --body-model for the real one)");
  } else {
    e.owned_body = std::make_unique<body::BodyModel>(body::load_body_model(options.body_model));
    std::string regressor = options.halpe_regressor;
    if (regressor.empty()) regressor = (fs::path(options.body_model).parent_path() / "J_regressor_halpe_smplx.npy").string();
    if (!fs::is_regular_file(regressor))
      throw wf::FormatError(regressor, "file", "the Halpe-26 regressor for --body-model is missing (give it with --halpe-regressor)");
    e.owned_halpe = std::make_unique<body::KeypointPlan>(body::make_keypoint_plan(
        *e.owned_body, body::load_keypoint_regressor(regressor, e.owned_body->num_vertices)));
    if (e.owned_halpe->num_keypoints() != features::kHalpeKeypoints)
      throw wf::FormatError(regressor, "regressor", "expected 26 Halpe keypoints, got " +
                                                        std::to_string(e.owned_halpe->num_keypoints()));
    e.body = e.owned_body.get();
    e.halpe = e.owned_halpe.get();
    e.description.push_back("body model: " + options.body_model + " (" + std::to_string(e.body->num_vertices) +
                            " vertices), Halpe regressor " + regressor);
  }
  if (e.body->num_joints < body::kSmplxBodyJoints)
    throw wf::FormatError(options.body_model, "kintree_table", "the body needs at least 22 joints");
  // The release's checkpoint loader copies the checkpoint's smpl.model.* into the body its guidance evaluates
  // (hand PCA coefficients, jaw and eye poses, expression): ours takes them as the body's defaults.
  CheckpointBody checkpoint = checkpoint_body_of(options.motion_weights);
  const std::string body_warning = body_mismatch_warning(checkpoint.v_template, *e.body);  // before the state moves it
  body::SmplxModuleState& state = checkpoint.state;
  if (!state.empty() && e.body->num_joints != body::kSmplxJoints) {
    e.description.push_back("body state from the motion weights' smpl.model.* not applied: the body has " +
                            std::to_string(e.body->num_joints) + " joints, not SMPL-X's 55");
  } else if (!state.empty()) {
    std::string skipped;
    const size_t per_vertex = 3 * state.expression.size();
    if (!state.expression.empty() && state.expr_dirs.size() != size_t(e.body->num_vertices) * per_vertex) {
      skipped = "; expression not applied: smpl.model.expr_dirs is not for this body's " +
                std::to_string(e.body->num_vertices) + " vertices";
      state.expression.clear();
      state.expr_dirs.clear();
    }
    if (!e.owned_body) e.owned_body = std::make_unique<body::BodyModel>(*e.body);
    try {
      e.body_state = body::apply_smplx_module_state(*e.owned_body, state);
    } catch (const std::invalid_argument& ex) {
      throw wf::FormatError(options.motion_weights, "smpl.model", ex.what());
    }
    e.body = e.owned_body.get();
    e.description.push_back("body state from the motion weights' smpl.model.* (as the release's checkpoint loader): " +
                            e.body_state->summary + skipped);
  }
  if (!body_warning.empty()) e.description.push_back(body_warning);
  return Engine(std::move(impl));
}

Generation Engine::generate(const ObjectInput& object, const GenerateOptions& options) const {
  const Impl& e = *impl_;
  Generation g;
  auto progress = [&](const char* stage, int step, int steps) {
    if (options.progress) options.progress(Progress{stage, step, steps});
  };
  auto log = [&](const std::string& line) {
    g.log.push_back(line);
    if (options.log) options.log(line);
  };
  if (e.untrained)
    log("NOTE: random untrained weights (seeded test weights) until the training issue lands: the motion is not a trained model's");

  // --- validate the request -------------------------------------------------------------------------------
  if (options.samples < 1 || options.samples > 1024) throw InputError("--batch: expected 1..1024 samples, got " + std::to_string(options.samples));
  const int steps = options.steps > 0 ? options.steps : e.velocity->config().sampler.steps;
  if (steps < 2 || steps > 10000) throw InputError("--steps: expected 2..10000 Euler steps, got " + std::to_string(steps));
  for (float w : {options.contact_guidance, options.smooth_guidance, options.prior_guidance})
    if (!std::isfinite(w)) throw InputError("guidance weights must be finite");
  // The prior's weight: the option, else the motion weights' manifest (config.sampler.prior_guidance).
  const float prior =
      options.prior_guidance >= 0 ? options.prior_guidance : e.velocity->config().sampler.prior_guidance;
  if (prior > 0 && !e.body_disc && !e.interaction_disc)
    throw InputError(std::string(options.prior_guidance >= 0 ? "--prior-guidance"
                                                             : "the motion weights' config.sampler.prior_guidance") +
                     ": discriminator guidance needs --body-disc-weights and/or --interaction-disc-weights");
  if (object.poses.ndim() != 3 || object.poses.dim(1) != 4 || object.poses.dim(2) != 4 || object.poses.dim(0) < 1)
    throw InputError("object poses: expected (T, 4, 4), got " + object.poses.shape().str());
  if (object.mesh.faces.empty()) throw InputError("object mesh: no triangles");
  const int64_t source_frames = object.poses.dim(0);
  const int64_t S = options.samples, T = kWindowFrames;

  sampling::Injection inject;
  if (!options.inject.empty()) {
    inject = sampling::read_injection(options.inject);
    log("inject: " + options.inject);
  }

  // --- window ---------------------------------------------------------------------------------------------
  progress("geometry", 0, 0);
  const features::ObjectWindow window = features::object_window(object.poses, object.frame_valid, 0, T);
  // What the networks read: the matrices as given (the release never repairs a pose), padded like the window.
  if (!object.given_poses.empty() && object.given_poses.shape() != object.poses.shape())
    throw InputError("object given_poses: expected " + object.poses.shape().str() + " like poses, got " +
                     object.given_poses.shape().str());
  const Tensor net_pose = window_frames(object.given_poses.empty() ? object.poses : object.given_poses, T);  // (T, 4, 4)
  g.real_frames = std::min(source_frames, T);
  if (source_frames > T)
    log("trajectory: " + std::to_string(source_frames) + " frames, trimmed to the first 128 (one window, as the release; "
        "overlapping windows come later)");
  else if (source_frames < T)
    log("trajectory: " + std::to_string(source_frames) + " frames, padded to 128 with all-zero poses marked invalid" +
        std::string(options.mask_padded_frames ? "; padded frames masked out of the contacts and the smoothness term"
                                               : "; conditioned and guided like real frames, as the release"));

  // --- geometry: the contact model's N surface points, affordance, the two BPS vectors ---------------------
  int64_t n_points = object.affordance.empty() ? pipeline::kDefaultAffordanceSamples : object.affordance.dim(0);
  if (!inject.affordance.empty()) n_points = inject.affordance.dim(0);
  Tensor points, normals;  // (N, 3) object frame
  if (!inject.surface_points.empty() || !inject.surface_normals.empty()) {
    if (inject.surface_points.empty() || inject.surface_normals.empty())
      throw InputError(options.inject + ": surface_points and surface_normals go together");
    points = inject.surface_points;
    normals = inject.surface_normals;
    require_shape(normals, points.shape(), options.inject + ": surface_normals");
    if (points.dim(0) != n_points && !(object.affordance.empty() && inject.affordance.empty())) {
      throw InputError(options.inject + ": surface_points has " + std::to_string(points.dim(0)) + " points, the affordance " +
                       std::to_string(n_points));
    }
    n_points = points.dim(0);
  } else {
    Rng rng(pipeline::kGeometrySeed, pipeline::kGeometryStreamContactSamples);
    const geometry::SurfaceSamples drawn = geometry::sample_surface(object.mesh, n_points, rng);
    points = drawn.points;
    normals = drawn.normals;
  }
  Tensor affordance = !inject.affordance.empty() ? inject.affordance : object.affordance;
  if (affordance.empty()) {
    affordance = pipeline::heuristic_affordance(points, normals, net_pose);  // it feeds the contact regressor
    log("affordance: geometric heuristic (side faces near the top high, bottom low; engine/pipeline/default_scene.h), "
        "no affordance network yet");
  } else if (affordance.dim(0) != n_points) {
    throw InputError("affordance: " + std::to_string(affordance.dim(0)) + " scores for " + std::to_string(n_points) + " surface points");
  }
  auto bps_for = [&](const Tensor& injected, const Tensor& basis, uint64_t stream, const char* key) {
    const Tensor& any = injected.empty() ? inject.bps : injected;
    if (!any.empty()) {
      require_shape(any, Shape{basis.dim(0)}, options.inject + ": " + key);
      return any;
    }
    Rng rng(pipeline::kGeometrySeed, stream);
    return geometry::object_bps(object.mesh, basis, rng);
  };
  const Tensor bps_contact = bps_for(inject.bps_contact, e.contact_basis, pipeline::kGeometryStreamContactBps, "bps_contact");
  const Tensor bps_motion = bps_for(inject.bps_motion, e.motion_basis, pipeline::kGeometryStreamMotionBps, "bps_motion");

  // --- contacts ----------------------------------------------------------------------------------------------
  progress("contacts", 0, 0);
  sampling::Dump dump;
  Tensor contact_points, contact_valid;  // (T, 2, 2, 3), (T, 2, 2)
  if (!inject.contact_points.empty() || !inject.contact_valid.empty()) {
    if (inject.contact_points.empty() || inject.contact_valid.empty())
      throw InputError(options.inject + ": contact_points and contact_valid go together");
    require_shape(inject.contact_points, Shape{T, 2, 2, 3}, options.inject + ": contact_points");
    require_shape(inject.contact_valid, Shape{T, 2, 2}, options.inject + ": contact_valid");
    contact_points = inject.contact_points;
    contact_valid = inject.contact_valid;
    log("contacts: injected");
  } else if (!object.contact_points.empty()) {
    contact_points = window_frames(object.contact_points, T);
    contact_valid = window_frames(object.contact_valid, T);
    log("contacts: from the contacts file");
  } else {
    const Tensor obj_points = features::contact_object_points(net_pose, points, normals, affordance);
    const models::ContactRegressor::Output c = e.contact->forward(bps_contact, net_pose, obj_points);
    contact_points = c.points;
    contact_valid = Tensor(c.logits.shape());
    for (int64_t i = 0; i < c.logits.numel(); ++i) contact_valid.data()[i] = 1.f / (1.f + std::exp(-c.logits.data()[i]));
    dump.contact_logits = c.logits;
    log("contacts: the contact regressor (validity = sigmoid probabilities, not thresholded, as the release)");
  }
  const features::ContactInputs contacts = features::make_contact_inputs(
      contact_points, contact_valid, options.mask_padded_frames ? window.valid : std::vector<uint8_t>{});
  dump.contact_points = contacts.points;

  // --- sampling ----------------------------------------------------------------------------------------------
  const models::VelocityTransformer& net = *e.velocity;
  const models::VelocityTransformer::Window cond =
      net.condition(net_pose, bps_motion, contacts.points, contacts.valid, contacts.normals);
  dump.cond = cond.cond;
  dump.obj_tokens = cond.obj_tokens;
  Tensor x0 = inject.x0.empty() ? sampling::make_noise(options.seed, S, T) : inject.x0;
  require_shape(x0, Shape{S, T, 2, kFeatureDim}, options.inject + ": x0");

  // K, the guidance weights and the guidance target come with the weights (config.sampler of the manifest);
  // options override them.
  sampling::SamplerOptions so = sampling::defaults_for(net.config());
  so.steps = steps;
  if (options.contact_guidance >= 0) so.contact_weight = options.contact_guidance;
  if (options.smooth_guidance >= 0) so.smooth_weight = options.smooth_guidance;
  so.prior_weight = prior;
  so.hand_order = options.release_hand_order ? features::HandOrder::Release : features::HandOrder::Storage;
  so.mask_padded_frames = options.mask_padded_frames;
  so.record_steps = !options.dump.empty();
  sampling::GuidanceContext context;
  context.body = e.body;
  context.halpe = e.halpe;
  context.mean = &net.global_mean();
  context.std = &net.global_std();
  context.contact_points = &contacts.points;
  context.contact_valid = &contacts.valid;
  context.frame_valid = window.valid;
  context.body_disc = e.body_disc ? &*e.body_disc : nullptr;
  context.interaction_disc = e.interaction_disc ? &*e.interaction_disc : nullptr;
  // The sampler evaluates the network once per Euler step (through one of the two functions below, by the
  // guidance target), so counting calls is counting steps.
  int calls = 0;
  Arena arena;
  const sampling::VelocityFn velocity = [&](const Tensor& x, float t, Tensor& v) {
    progress("sampling", calls++, steps);
    net.velocity(cond, x, t, v, arena);
  };
  if (so.guidance_target == sampling::GuidanceTarget::PredictedClean) {
    const sampling::VelocityVjpFn vjp = sampling::tape_velocity_vjp(
        [&](Tape& tape, Var x, float t) { return net.velocity_tape(tape, cond, x, t); });
    context.velocity_vjp = [&, vjp](const Tensor& x, float t) {
      progress("sampling", calls++, steps);
      return vjp(x, t);
    };
    log("guidance: on the predicted clean sample x1_hat (the weights' manifest asks for it)");
  }
  char line[160];
  std::snprintf(line, sizeof line, "sampling: %d Euler steps, %lld sample(s), seed %llu, guidance contact %g smooth %g prior %g",
                steps, static_cast<long long>(S), static_cast<unsigned long long>(options.seed), so.contact_weight,
                so.smooth_weight, so.prior_weight);
  log(line);
  if (options.physics) log("physics: --physics asked for, but the stability stage is not built yet");
  sampling::SampleResult result = sampling::guided_sample(velocity, x0, context, so, sampling::identity_stage_hook());
  progress("sampling", steps, steps);
  for (auto& l : result.log) log(l);

  // --- decoding ----------------------------------------------------------------------------------------------
  progress("decoding", 0, 0);
  g.motion = output::MotionFile::zeros(S, T);
  pipeline::decode_motion(*e.body, result.out, window.valid, g.motion, g.rotations);
  for (int64_t t = 0; t < T; ++t) g.motion.valid[size_t(t)] = window.valid[size_t(t)];
  std::copy(window.obj_pose.data(), window.obj_pose.data() + T * 16, g.motion.object_poses.begin());
  const int64_t per_sample = T * 2 * 2;
  for (int64_t s = 0; s < S; ++s)
    for (int64_t i = 0; i < per_sample; ++i) {
      for (int c = 0; c < 3; ++c)
        g.motion.contact_points[size_t((s * per_sample + i) * 3 + c)] = contacts.points.data()[i * 3 + c];
      // a padded frame carries no contacts in the outputs, whatever the guidance pulled towards there
      const bool real = window.valid[size_t(i / 4)] != 0;
      g.motion.contact_valid[size_t(s * per_sample + i)] = real && contacts.valid.data()[i] > 0.5f ? 1.f : 0.f;
    }
  nlohmann::json meta = nlohmann::json::parse(output::make_motion_meta({options.seed, steps, "release", e.motion_provenance}));
  meta["samples"] = S;
  meta["contact_weights_provenance"] = e.contact_provenance;  // an object, as weights_provenance
  meta["guidance"] = {{"contact", so.contact_weight}, {"smooth", so.smooth_weight}, {"prior", so.prior_weight}};
  meta["physics"] = options.physics ? "asked; stability stage not built yet (identity)" : "off";
  meta["trained_weights"] = !e.untrained;
  meta["source_frames"] = source_frames;
  meta["mask_padded_frames"] = options.mask_padded_frames;
  // The body's defaults for the joints motion.npz does not hold (22..54) and the expression in its template, so
  // that the file re-poses to its own joints and scene.glb with any SMPL-X implementation.
  if (e.body_state)
    meta["body_state"] = {{"source", "smpl.model.* of the motion weights"}, {"applied", e.body_state->summary},
                          {"joints_22_54_axis_angle", e.body_state->default_pose},
                          {"expression", e.body_state->expression}};
  meta["contact_valid_threshold"] = 0.5;
  g.motion.meta_json = meta.dump();

  if (!options.dump.empty()) {
    dump.x_steps = std::move(result.x_steps);
    dump.v_steps = std::move(result.v_steps);
    dump.out = result.out;
    if (!inject.probe_x.empty()) {
      if (!inject.has_probe_t) throw InputError(options.inject + ": probe_x needs probe_t");
      require_shape(inject.probe_x, Shape{T, 2, kFeatureDim}, options.inject + ": probe_x");
      dump.probe_velocity = net.velocity(cond, inject.probe_x.reshape({1, T, 2, kFeatureDim}), inject.probe_t)
                                .reshape({T, 2, kFeatureDim});
    }
    try {
      sampling::write_dump(options.dump, dump);
    } catch (const std::exception& ex) {
      throw OutputError(std::string("--dump: ") + ex.what());
    }
    log("dump: " + options.dump);
  }
  return g;
}

void Engine::write_outputs(const Generation& generation, const ObjectInput& object, const std::string& folder) const {
  pipeline::write_generation_outputs(*impl_->body, generation, object, folder);
}

// ---------------------------------------------------------------------------------------------------------
// Decoding
// ---------------------------------------------------------------------------------------------------------
namespace pipeline {

void decode_motion(const body::BodyModel& body, const Tensor& out, const std::vector<uint8_t>& frame_valid,
                   output::MotionFile& motion, std::vector<float>& rotations) {
  const int64_t S = out.dim(0), T = out.dim(1);
  constexpr int64_t P = 2, J = body::kSmplxBodyJoints;
  rotations.assign(size_t(S * P * T * J * 9), 0.f);
  for (int64_t s = 0; s < S; ++s)
    for (int64_t p = 0; p < P; ++p) {
      const Tensor person = out.select(0, s).select(1, p).contiguous();  // (T, 235)
      const features::PersonParams params = features::decode_person(person);
      const int64_t sp = s * P + p;
      // betas: the mean over valid frames of the per-frame prediction (DESIGN.md §5b), one shape per person.
      double sum[features::kNumBetas] = {};
      int64_t counted = 0;
      for (int64_t t = 0; t < T; ++t) {
        if (!frame_valid.empty() && !frame_valid[size_t(t)]) continue;
        ++counted;
        for (int b = 0; b < features::kNumBetas; ++b) sum[b] += params.betas.at(t, b);
      }
      Tensor betas({T, features::kNumBetas});  // betas: (T, 10) the mean, repeated for the body forward
      for (int b = 0; b < features::kNumBetas; ++b) {
        const float mean = counted ? float(sum[b] / double(counted)) : 0.f;
        motion.betas[size_t(sp * features::kNumBetas + b)] = mean;
        for (int64_t t = 0; t < T; ++t) betas.at(t, b) = mean;
      }
      Tensor rot({T, J, 9});  // rot: (T, 22, 9) the body's joints (SMPL joints 22/23 are dropped, §6)
      for (int64_t t = 0; t < T; ++t) {
        for (int64_t j = 0; j < J; ++j)
          for (int k = 0; k < 9; ++k) rot.data()[(t * J + j) * 9 + k] = params.rotations.data()[(t * features::kPoseJoints + j) * 9 + k];
        for (int c = 0; c < 3; ++c) {
          motion.global_orient[size_t((sp * T + t) * 3 + c)] = params.pose_axis_angle.at(t, 0, c);
          motion.transl[size_t((sp * T + t) * 3 + c)] = params.transl.at(t, c);
        }
        for (int64_t j = 1; j < J; ++j)
          for (int c = 0; c < 3; ++c)
            motion.body_pose[size_t(((sp * T + t) * (J - 1) + (j - 1)) * 3 + c)] = params.pose_axis_angle.at(t, j, c);
      }
      std::copy(rot.data(), rot.data() + rot.numel(), rotations.begin() + sp * T * J * 9);
      const body::BodyOutputs bo = body::body_forward(body, rot, betas, params.transl, {});
      // joints: (T, 55, 3); a body with fewer joints than SMPL-X leaves the rest at zero.
      const int64_t joints = std::min<int64_t>(bo.joints.dim(1), output::kMotionJoints);
      for (int64_t t = 0; t < T; ++t)
        for (int64_t j = 0; j < joints; ++j)
          for (int c = 0; c < 3; ++c)
            motion.joints[size_t(((sp * T + t) * output::kMotionJoints + j) * 3 + c)] = bo.joints.at(t, j, c);
    }
}

}  // namespace pipeline

}  // namespace stacom
