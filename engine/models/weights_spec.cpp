// engine/models/weights_spec.cpp — see weights_spec.h.
#include "engine/models/weights_spec.h"

#include <stdexcept>

namespace stacom::models {

void add_linear(std::vector<wf::TensorSpec>& specs, const std::string& prefix, int64_t in, int64_t out) {
  specs.push_back({prefix + ".weight", {out, in}});
  specs.push_back({prefix + ".bias", {out}});
}

void add_layer_norm(std::vector<wf::TensorSpec>& specs, const std::string& prefix, int64_t d) {
  specs.push_back({prefix + ".weight", {d}});
  specs.push_back({prefix + ".bias", {d}});
}

void add_mha(std::vector<wf::TensorSpec>& specs, const std::string& prefix, int64_t d) {
  specs.push_back({prefix + ".in_proj_weight", {3 * d, d}});
  specs.push_back({prefix + ".in_proj_bias", {3 * d}});
  add_linear(specs, prefix + ".out_proj", d, d);
}

std::map<std::string, Tensor> take_params(const std::vector<wf::TensorSpec>& specs, const TensorSource& source,
                                          const char* model) {
  std::map<std::string, Tensor> params;
  for (const auto& spec : specs) {
    Shape shape;
    shape.nd = int(spec.shape.size());
    for (int i = 0; i < shape.nd; ++i) shape.d[i] = spec.shape[i];
    Tensor t = source(spec.name, shape).contiguous();
    if (t.shape() != shape)
      throw std::invalid_argument(std::string(model) + ": tensor " + spec.name + ": expected " + shape.str() +
                                  ", got " + t.shape().str());
    params[spec.name] = t.clone();
  }
  return params;
}

const Tensor& find_param(const std::map<std::string, Tensor>& params, const std::string& name, const char* model) {
  auto it = params.find(name);
  if (it == params.end()) throw std::out_of_range(std::string(model) + ": no tensor named " + name);
  return it->second;
}

TensorSource file_tensors(const wf::WeightsFile& file) {
  return [&file](const std::string& name, const Shape&) { return file.load(name); };
}

void check_architecture(const wf::WeightsFile& file, const char* expected) {
  const std::string& got = file.manifest().architecture;
  if (got != expected)
    throw wf::FormatError(file.path(), "architecture",
                          std::string("expected \"") + expected + "\", got \"" + got + "\"");
}

int config_int(const nlohmann::json& config, const char* key, int fallback, const std::string& file, int64_t max,
               const char* expected) {
  if (!config.contains(key)) return fallback;
  const auto& v = config.at(key);
  if (!v.is_number_integer() || v.get<int64_t>() < 1 || v.get<int64_t>() > max)
    throw wf::FormatError(file, std::string("config.") + key, std::string(expected) + ", got " + v.dump());
  return v.get<int>();
}

float config_positive_float(const nlohmann::json& config, const char* key, float fallback, const std::string& file) {
  if (!config.contains(key)) return fallback;
  const auto& v = config.at(key);
  if (!v.is_number() || !(v.get<double>() > 0))
    throw wf::FormatError(file, std::string("config.") + key, "expected a positive number, got " + v.dump());
  return v.get<float>();
}

}  // namespace stacom::models
