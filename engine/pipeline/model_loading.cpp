// engine/pipeline/model_loading.cpp — Engine::load's stage: the networks (or the embedded trained defaults), the
// BPS bases, the body model with its Halpe regressor, and the SMPL-X module state a converted checkpoint carries.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <optional>
#include <type_traits>

#include "engine/body/synthetic_body.h"
#include "engine/geometry/bps.h"
#include "engine/models/default_models.h"
#include "engine/pipeline/pipeline.h"
#include "engine/pipeline/stages.h"
#include "engine/random.h"
#include "weights_format/manifest.h"

namespace stacom::pipeline {

namespace fs = std::filesystem;

namespace {

// The BPS basis a weights file carries (manifest "bps": {"basis": name}) for a network of `points` basis points,
// or nullopt.
std::optional<Tensor> manifest_bps_basis(const wf::WeightsFile& file, int64_t points) {
  const nlohmann::json& bps = file.manifest().bps;
  if (!bps.is_object() || !bps.contains("basis") || !bps["basis"].is_string()) return std::nullopt;
  const std::string name = bps["basis"].get<std::string>();
  Tensor basis = file.load(name);
  if (basis.ndim() != 2 || basis.dim(1) != 3)
    throw wf::FormatError(file.path(), name, "BPS basis must be (N, 3), got " + basis.shape().str());
  if (basis.dim(0) != points)
    throw wf::FormatError(
        file.path(), name,
        "has " + std::to_string(basis.dim(0)) + " points, the network expects " + std::to_string(points));
  for (int64_t i = 0; i < basis.numel(); ++i)
    if (!std::isfinite(basis.data()[i]))
      throw wf::FormatError(file.path(), name, "non-finite value at flat index " + std::to_string(i));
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

// One network (velocity transformer or contact regressor) from `path`, or, when `path` is empty, the embedded
// default this project trained (models/default, engine/models/default_models.h); records the provenance, the BPS
// basis the file carries and a description line.
template <class Model>
void load_network(const std::string& path, const char* label, models::DefaultModel fallback,
                  std::optional<Model>& model, Tensor& basis, nlohmann::json& provenance, bool& untrained,
                  std::vector<std::string>& description) {
  const wf::WeightsFile file = path.empty() ? models::open_default_model(fallback) : wf::WeightsFile::open(path);
  model.emplace(Model::load(file));
  if (auto b = manifest_bps_basis(file, model->config().bps_dim)) basis = *b;
  provenance = provenance_of(file.manifest().provenance);
  const bool is_trained = trained(file.manifest().provenance);
  untrained = untrained || !is_trained;
  std::string line = std::string(label) + " weights: " + file.path() + " (" + file.manifest().architecture + ")";
  if (!is_trained) line += ": seeded RANDOM test weights, not a trained model";
  else if (path.empty()) line += ", trained by this project on procedural data (stacom synth), not on captured motion";
  description.push_back(line);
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
    if (!shape_ok(t))
      throw wf::FormatError(motion_weights, key, std::string("expected ") + expected + ", got " + t.shape().str());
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
  const auto rows_of_45 = [](const Tensor& t) {
    return t.ndim() == 2 && t.dim(1) == 45 && t.dim(0) >= 1 && t.dim(0) <= 45;
  };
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
      throw wf::FormatError(motion_weights, "smpl.model.v_template",
                            "expected (V, 3), got " + cb.v_template.shape().str());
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

Models load_models(const EngineOptions& options) {
  Models e;
  for (const std::string* p : {&options.motion_weights, &options.contact_weights, &options.body_model,
                               &options.halpe_regressor, &options.body_disc_weights, &options.interaction_disc_weights})
    if (!p->empty() && !fs::exists(*p)) throw wf::FormatError(*p, "file", "does not exist");

  load_network(options.motion_weights, "motion", models::DefaultModel::Velocity, e.velocity, e.motion_basis,
               e.motion_provenance, e.untrained, e.description);
  load_network(options.contact_weights, "contact", models::DefaultModel::Contact, e.contact, e.contact_basis,
               e.contact_provenance, e.untrained, e.description);
  // The default discriminators were trained against the default motion network's samples: they come with it (so
  // --prior-guidance needs no further flags), and only with it.
  const bool default_priors =
      options.motion_weights.empty() && options.body_disc_weights.empty() && options.interaction_disc_weights.empty();
  const auto load_discriminator = [&](auto& slot, const std::string& path, models::DefaultModel fallback,
                                      const char* label) {
    using Model = typename std::decay_t<decltype(slot)>::value_type;
    if (path.empty() && !default_priors) return;
    const wf::WeightsFile file = path.empty() ? models::open_default_model(fallback) : wf::WeightsFile::open(path);
    slot.emplace(Model::load(file));
    e.description.push_back(std::string(label) + ": " + file.path());
  };
  load_discriminator(e.body_disc, options.body_disc_weights, models::DefaultModel::BodyDiscriminator,
                     "body discriminator");
  load_discriminator(e.interaction_disc, options.interaction_disc_weights,
                     models::DefaultModel::InteractionDiscriminator, "interaction discriminator");
  // A basis the weights do not carry: ours, uniform in the unit ball (geometry/bps.h; not numpy's basis).
  for (auto [basis, dim] : {std::pair{&e.motion_basis, e.velocity->config().bps_dim},
                            std::pair{&e.contact_basis, e.contact->config().bps_dim}}) {
    if (!basis->empty()) continue;
    Rng rng(kBpsBasisSeed);
    *basis = geometry::generate_bps_basis(dim, rng);
  }

  if (options.body_model.empty()) {
    e.body = &body::default_body_model();
    e.halpe = &body::default_halpe_plan();
    e.description.push_back("body model: the synthetic stand-in (not SMPL-X; --body-model for the real one)");
  } else {
    e.owned_body = std::make_unique<body::BodyModel>(body::load_body_model(options.body_model));
    e.owned_halpe = std::make_unique<body::KeypointPlan>(
        body::load_halpe_plan(*e.owned_body, options.body_model, options.halpe_regressor));
    e.body = e.owned_body.get();
    e.halpe = e.owned_halpe.get();
    e.description.push_back("body model: " + options.body_model + " (" + std::to_string(e.body->num_vertices) +
                            " vertices), Halpe regressor " +
                            body::halpe_regressor_path(options.body_model, options.halpe_regressor));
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
  return e;
}

}  // namespace stacom::pipeline
