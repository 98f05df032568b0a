// engine/models/weights_spec.h — what the networks' loaders share: their state_dict tensor lists, built from
// the torch modules they mirror (nn.Linear, nn.LayerNorm, nn.MultiheadAttention); their parameter tables,
// filled from a tensor source with every shape checked; and the manifest's "architecture" and "config"
// fields, read with errors that name the field (wf::FormatError).
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "kernels/tensor.h"
#include "weights_format/manifest.h"

namespace stacom::models {

// Supplies tensor `name` of shape `shape` (e.g. from a WeightsFile or the test-weight generator).
using TensorSource = std::function<Tensor(const std::string& name, const Shape& shape)>;

// state_dict entries of one torch module, appended in its registration order.
//   nn.Linear(in, out):         <prefix>.weight (out, in), <prefix>.bias (out)
//   nn.LayerNorm(d):            <prefix>.weight (d), <prefix>.bias (d)
//   nn.MultiheadAttention(d):   <prefix>.in_proj_weight (3d, d), <prefix>.in_proj_bias (3d), <prefix>.out_proj
void add_linear(std::vector<wf::TensorSpec>& specs, const std::string& prefix, int64_t in, int64_t out);
void add_layer_norm(std::vector<wf::TensorSpec>& specs, const std::string& prefix, int64_t d);
void add_mha(std::vector<wf::TensorSpec>& specs, const std::string& prefix, int64_t d);

// Every tensor of `specs` from `source` as an owned contiguous copy. A tensor of another shape throws
// std::invalid_argument "<model>: tensor <name>: expected <shape>, got <shape>".
std::map<std::string, Tensor> take_params(const std::vector<wf::TensorSpec>& specs, const TensorSource& source,
                                          const char* model);
// params[name]; an unknown name throws std::out_of_range "<model>: no tensor named <name>".
const Tensor& find_param(const std::map<std::string, Tensor>& params, const std::string& name, const char* model);

// The tensors of an open weights file as a source (the file must outlive the source).
TensorSource file_tensors(const wf::WeightsFile& file);
// Throws wf::FormatError (field "architecture") unless the manifest names `expected`.
void check_architecture(const wf::WeightsFile& file, const char* expected);

// config.<key>: an integer in [1, max], or `fallback` when the key is absent; anything else throws
// wf::FormatError(file, "config.<key>", "<expected>, got <value>").
int config_int(const nlohmann::json& config, const char* key, int fallback, const std::string& file,
               int64_t max = int64_t(1) << 24, const char* expected = "expected a positive integer");
// config.<key>: a number > 0, or `fallback` when the key is absent (wf::FormatError otherwise).
float config_positive_float(const nlohmann::json& config, const char* key, float fallback, const std::string& file);

}  // namespace stacom::models
