// engine/models/test_model_files.cpp — see test_model_files.h. The manifest fields mirror
// tools/reference/convert_checkpoint.py (model_config, SAMPLER_CONFIG, write_model) and
// make_random_weights.py (provenance). One difference, stated in the manifest: the BPS basis is ours
// (engine/geometry/bps.h generate_bps_basis with seed 42), not numpy's default_rng(42) basis, which C++ does
// not reproduce; the pipeline reads whichever basis a file carries.
#include "engine/models/test_model_files.h"

#include <stdexcept>

#include "engine/geometry/bps.h"
#include "engine/models/discriminators.h"
#include "engine/models/test_models.h"
#include "engine/random.h"

namespace stacom::models {

namespace {

nlohmann::json velocity_config_json(const models::VelocityConfig& c) {
  return {{"d_model", c.d_model},
          {"num_heads", c.num_heads},
          {"num_layers", c.num_layers},
          {"ff_size", c.ff_size},
          {"cond_dim", c.cond_dim},
          {"time_fourier_dim", c.time_fourier_dim},
          {"bps_dim", c.bps_dim},
          {"max_len", c.max_len},
          {"layer_norm_eps", 1e-5},
          {"adaln_eps", 1e-6},
          {"dropout", 0.1},
          {"feature_dim", models::kFeatureDim},
          {"activation", "gelu_erf"},
          {"attention_add_zero_attn", true},
          {"positional_encoding", "interleaved_sin_cos"},
          {"sampler",
           {{"steps", 30},
            {"integration_strength", 1.0},
            {"contact_guidance", 200.0},
            {"smooth_guidance", 400.0},
            {"smooth_schedule", "linear_k_over_K_until_K_minus_2"},
            {"prior_guidance", 0.0},
            {"guidance_wrt", "x_k"},
            {"contact_hand_keypoints_release", {10, 9}},
            {"contact_betas", "normalised"},
            {"physics_step", 28}}}};
}

nlohmann::json contact_config_json(const models::ContactConfig& c) {
  return {{"hidden_dim", c.hidden_dim},
          {"num_heads", c.num_heads},
          {"num_layers", c.num_layers},
          {"ff_size", c.ff_size},
          {"point_feat_dim", c.point_feat_dim},
          {"point_input_dim", c.point_input_dim},
          {"bps_dim", c.bps_dim},
          {"layer_norm_eps", 1e-5},
          {"dropout", 0.1},
          {"activation", "gelu_erf"},
          {"encoder_norm", "post"},
          {"num_queries", 4},
          {"query_order", "person*2+hand"},
          {"valid_output", "sigmoid_probability"}};
}

template <class Model>
void add_tensors(const Model& model, const std::vector<wf::TensorSpec>& specs, wf::NamedArrays& out) {
  for (const wf::TensorSpec& s : specs) out.emplace_back(s.name, wf::NpyArray::from_tensor(model.param(s.name)));
}

}  // namespace

wf::NamedArrays release_test_tensors(const std::string& arch, const std::string& size, uint64_t seed, wf::Manifest& m) {
  if (size != "full" && size != "reduced") throw std::invalid_argument("--size must be full or reduced, got " + size);
  const bool full = size == "full";
  wf::NamedArrays t;
  int bps_dim = 0;
  if (arch == "velocity") {
    const models::VelocityConfig cfg = full ? models::VelocityConfig::full() : models::VelocityConfig::reduced();
    add_tensors(models::make_test_velocity(cfg, seed), models::velocity_tensor_specs(cfg), t);
    m.architecture = models::kVelocityArchitecture;
    m.config = velocity_config_json(cfg);
    m.normalisation = {{"mean", "global_mean"}, {"std", "global_std"}, {"dim", models::kFeatureDim}};
    bps_dim = cfg.bps_dim;
  } else if (arch == "contact") {
    const models::ContactConfig cfg = full ? models::ContactConfig::full() : models::ContactConfig::reduced();
    add_tensors(models::make_test_contact(cfg, seed), models::contact_tensor_specs(cfg), t);
    m.architecture = models::kContactArchitecture;
    m.config = contact_config_json(cfg);
    bps_dim = cfg.bps_dim;
  } else if (arch == "body-disc") {
    const models::BodyDiscConfig cfg = full ? models::BodyDiscConfig::full() : models::BodyDiscConfig::reduced();
    add_tensors(models::make_test_body_disc(cfg, seed), models::body_disc_tensor_specs(cfg), t);
    m.architecture = models::kBodyDiscArchitecture;
    m.config = {{"num_joints", cfg.num_joints},
                {"channels", cfg.channels},
                {"hidden_dim", cfg.hidden_dim},
                {"joint_weights", cfg.joint_weights},
                {"log_d", "logsigmoid(weighted mean)"}};
  } else if (arch == "interaction-disc") {
    const models::InteractionDiscConfig cfg =
        full ? models::InteractionDiscConfig::full() : models::InteractionDiscConfig::reduced();
    add_tensors(models::make_test_interaction_disc(cfg, seed), models::interaction_disc_tensor_specs(cfg), t);
    m.architecture = models::kInteractionDiscArchitecture;
    m.config = {{"input_dim", cfg.input_dim}, {"hidden1", cfg.hidden1},     {"hidden2", cfg.hidden2},
                {"negative_slope", 0.2},      {"activation", "leaky_relu"}, {"log_d", "logsigmoid(logit)"}};
  } else {
    throw std::invalid_argument("--arch must be velocity, contact, body-disc or interaction-disc, got " + arch);
  }
  m.provenance = {{"source", "random test weights"},
                  {"generator", "stacom test-weight hash (weights_format/SPEC.md section 8)"},
                  {"seed", seed},
                  {"script", "stacom make-test-weights"},
                  {"statistics", "mean 0, std 1"},
                  {"trained", false}};
  if (bps_dim == 0) return t;  // the discriminators see no object: no BPS basis (as convert_checkpoint.py)
  Rng rng(42);
  t.emplace_back("bps_basis", wf::NpyArray::from_tensor(geometry::generate_bps_basis(bps_dim, rng)));
  m.bps = {{"basis", "bps_basis"},
           {"num_points", bps_dim},
           {"seed", 42},
           {"generator", "stacom Rng (engine/random.h) uniform in the unit ball; not numpy's default_rng basis"},
           {"surface_samples", 4096},
           {"check", "not checked (not the release's numpy basis)"}};
  return t;
}

void write_release_test_weights(const std::string& path, const std::string& arch, const std::string& size,
                                uint64_t seed) {
  wf::Manifest m;
  const wf::NamedArrays tensors = release_test_tensors(arch, size, seed, m);
  const bool as_npz = path.size() > 4 && path.compare(path.size() - 4, 4, ".npz") == 0;
  wf::write_weights(path, m, tensors, as_npz);
}

}  // namespace stacom::models
