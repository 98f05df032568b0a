// engine/models/velocity_config.cpp — VelocityConfig (velocity_transformer.h): the release's sizes, the
// reduced test sizes, and the manifest's "config" object parsed and validated (bad values throw
// wf::FormatError naming the field).
#include <cmath>
#include <string>

#include "engine/models/velocity_transformer.h"
#include "engine/models/weights_spec.h"

namespace stacom::models {

VelocityConfig VelocityConfig::full() { return VelocityConfig{}; }

VelocityConfig VelocityConfig::reduced() {
  VelocityConfig c;
  c.d_model = 64;
  c.num_heads = 4;
  c.num_layers = 2;
  c.ff_size = 128;
  c.cond_dim = 32;
  c.time_fourier_dim = 32;
  return c;
}

VelocityConfig VelocityConfig::from_json(const nlohmann::json& config, const std::string& file) {
  if (!config.is_object()) throw wf::FormatError(file, "config", "expected an object");
  VelocityConfig c;
  c.d_model = config_int(config, "d_model", c.d_model, file);
  c.num_heads = config_int(config, "num_heads", c.num_heads, file);
  c.num_layers = config_int(config, "num_layers", c.num_layers, file);
  c.ff_size = config_int(config, "ff_size", c.ff_size, file);
  c.cond_dim = config_int(config, "cond_dim", c.cond_dim, file);
  c.time_fourier_dim = config_int(config, "time_fourier_dim", c.time_fourier_dim, file);
  c.bps_dim = config_int(config, "bps_dim", c.bps_dim, file);
  c.max_len = config_int(config, "max_len", c.max_len, file);
  c.layer_norm_eps = config_positive_float(config, "layer_norm_eps", c.layer_norm_eps, file);
  c.adaln_eps = config_positive_float(config, "adaln_eps", c.adaln_eps, file);
  if (c.d_model % c.num_heads != 0)
    throw wf::FormatError(
        file, "config.num_heads",
        "d_model " + std::to_string(c.d_model) + " is not divisible by " + std::to_string(c.num_heads) + " heads");
  if (c.d_model % 2 != 0) throw wf::FormatError(file, "config.d_model", "must be even (positional encoding)");
  if (c.time_fourier_dim % 2 != 0 || c.time_fourier_dim < 4)
    throw wf::FormatError(file, "config.time_fourier_dim", "must be even and >= 4");
  if (config.contains("feature_dim") && config.at("feature_dim") != kFeatureDim)
    throw wf::FormatError(file, "config.feature_dim", "expected 235, got " + config.at("feature_dim").dump());
  // config.sampler (convert_checkpoint.py SAMPLER_CONFIG): the sampling defaults that come with the weights.
  if (config.contains("sampler")) {
    const nlohmann::json& s = config.at("sampler");
    if (!s.is_object()) throw wf::FormatError(file, "config.sampler", "expected an object");
    if (s.contains("steps")) {
      const auto& v = s.at("steps");
      if (!v.is_number_integer() || v.get<int64_t>() < 1 || v.get<int64_t>() > 100000)
        throw wf::FormatError(file, "config.sampler.steps", "expected a positive integer, got " + v.dump());
      c.sampler.steps = v.get<int>();
    }
    auto weight = [&](const char* key, float& value, bool zero_allowed) {
      if (!s.contains(key)) return;
      const auto& v = s.at(key);
      if (!v.is_number() || !std::isfinite(v.get<double>()) || v.get<double>() < 0 ||
          (!zero_allowed && v.get<double>() == 0))
        throw wf::FormatError(
            file, std::string("config.sampler.") + key,
            std::string(zero_allowed ? "expected a number >= 0" : "expected a positive number") + ", got " + v.dump());
      value = v.get<float>();
    };
    weight("integration_strength", c.sampler.integration_strength, false);
    weight("contact_guidance", c.sampler.contact_guidance, true);
    weight("smooth_guidance", c.sampler.smooth_guidance, true);
    weight("prior_guidance", c.sampler.prior_guidance, true);
    if (s.contains("guidance_wrt")) {
      const auto& v = s.at("guidance_wrt");
      if (v != "x_k" && v != "x1_hat")
        throw wf::FormatError(file, "config.sampler.guidance_wrt", "expected \"x_k\" or \"x1_hat\", got " + v.dump());
      c.sampler.guidance_on_predicted_clean = v == "x1_hat";
    }
  }
  return c;
}

}  // namespace stacom::models
