// tools/cli/make_test_weights.cpp — `stacom make-test-weights --out PATH [--seed N]`: a small seeded "test-mlp"
// model from the deterministic generator of weights_format/SPEC.md §8, so that a fresh build has a file to
// inspect; with `--arch velocity|contact|body-disc|interaction-disc --size full|reduced` a model of one of the
// release's architectures (engine/models/test_model_files.h). Random weights: never a trained model.
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "engine/models/test_model_files.h"
#include "tools/cli/commands.h"
#include "weights_format/manifest.h"
#include "weights_format/npy.h"
#include "weights_format/test_weights.h"

namespace stacom::cli {

namespace fs = std::filesystem;

namespace {

bool ends_with_npz(const std::string& path) { return fs::path(path).extension() == ".npz"; }

// The "test-mlp" architecture: LayerNorm → Linear → GELU → Linear, with input statistics.
wf::NamedArrays test_mlp_tensors(uint64_t seed, wf::Manifest& m) {
  constexpr int64_t d_in = 16, d_hidden = 32, d_out = 8;
  m.architecture = "test-mlp";
  m.config = {{"d_in", d_in}, {"d_hidden", d_hidden}, {"d_out", d_out}, {"activation", "gelu_erf"}, {"norm_eps", 1e-5}};
  m.normalisation = {{"mean", "feature_mean"}, {"std", "feature_std"}};
  m.provenance = {{"generator", "stacom test-weight hash (weights_format/SPEC.md section 8)"},
                  {"seed", seed},
                  {"tool", "stacom make-test-weights"},
                  {"trained", false}};
  wf::NamedArrays t;
  auto gen = [&](const std::string& name, std::vector<int64_t> shape) {
    t.emplace_back(name, wf::test_weight_array(seed, name, shape));
  };
  gen("input_norm.weight", {d_in});
  gen("input_norm.bias", {d_in});
  gen("layers.0.weight", {d_hidden, d_in});
  gen("layers.0.bias", {d_hidden});
  gen("layers.1.weight", {d_out, d_hidden});
  gen("layers.1.bias", {d_out});
  // Statistics are buffers, not generated: the architecture defines them (identity normalisation).
  const std::vector<float> zeros(d_in, 0.f), ones(d_in, 1.f);
  t.emplace_back("feature_mean", wf::NpyArray::from_float32(zeros.data(), {d_in}));
  t.emplace_back("feature_std", wf::NpyArray::from_float32(ones.data(), {d_in}));
  return t;
}

}  // namespace

void add_make_test_weights_command(CLI::App& app) {
  CLI::App* make = app.add_subcommand("make-test-weights",
                                      "Write a seeded test model (random weights from the deterministic generator; "
                                      "not a trained model)");
  auto out = std::make_shared<std::string>();
  auto seed = std::make_shared<uint64_t>(1);
  auto compress = std::make_shared<bool>(false);
  auto arch = std::make_shared<std::string>("test-mlp");
  auto size = std::make_shared<std::string>("reduced");
  make->add_option("--out", *out, "output: a folder, or a file ending in .npz")->required();
  make->add_option("--seed", *seed, "generator seed (default 1)");
  make->add_flag("--compress", *compress, "deflate the .npz members");
  make->add_option("--arch", *arch,
                   "test-mlp (default), or a release architecture: velocity, contact, body-disc, "
                   "interaction-disc (engine/models/test_model_files.h)")
      ->check(CLI::IsMember({"test-mlp", "velocity", "contact", "body-disc", "interaction-disc"}));
  make->add_option("--size", *size, "release architectures: full (the release's sizes) or reduced (default)")
      ->check(CLI::IsMember({"full", "reduced"}));
  make->callback([out, seed, compress, arch, size] {
    wf::Manifest m;
    const wf::NamedArrays tensors =
        *arch == "test-mlp" ? test_mlp_tensors(*seed, m) : models::release_test_tensors(*arch, *size, *seed, m);
    const bool as_npz = ends_with_npz(*out);
    const fs::path parent = fs::path(*out).parent_path();
    std::error_code ec;
    if (!parent.empty()) fs::create_directories(parent, ec);  // a failure shows up as the write's error
    wf::write_weights(*out, m, tensors, as_npz, *compress);
    std::printf("wrote %s (%s, %zu tensors, seed %llu): seeded test weights, not a trained model\n", out->c_str(),
                as_npz ? ".npz" : "folder", tensors.size(), static_cast<unsigned long long>(*seed));
  });
}

}  // namespace stacom::cli
