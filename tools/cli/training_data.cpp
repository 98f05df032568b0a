// tools/cli/training_data.cpp — `stacom training-data`: a data set in the layout of engine/synth/dataset.h (what
// `stacom synth` writes, or a user's own in that layout: docs/TRAINING.md §1) → one <id>.npz of training arrays per
// sequence (engine/synth/training_arrays.h), the BPS basis they were computed with (bps_basis.npy) and an index.json
// with each sequence's object, split and motion type. The training scripts of tools/train/ read this folder.
#include <omp.h>
#include <unistd.h>

#include <atomic>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "engine/body/body_model.h"
#include "engine/body/synthetic_body.h"
#include "engine/errors.h"
#include "engine/geometry/bps.h"
#include "engine/output/atomic_file.h"
#include "engine/pipeline/pipeline.h"
#include "engine/synth/training_arrays.h"
#include "tools/cli/commands.h"
#include "tools/cli/input_checks.h"
#include "tools/cli/progress.h"

namespace stacom::cli {

namespace {

namespace fs = std::filesystem;

struct TrainingDataArgs {
  std::string data, out, body_model, halpe_regressor, bps_basis;
  int64_t bps_points = 1024, bps_draws = 4;
  uint64_t seed = 1;
  int threads = 0;
  bool quiet = false;
};

struct Entry {
  std::string id, object;
  nlohmann::json record;
};

// The written sequences of the data set's index.json, each with its files checked to exist.
std::vector<Entry> dataset_entries(const fs::path& dir) {
  const fs::path index_path = dir / "index.json";
  std::ifstream in(index_path);
  if (!in) throw InputError(index_path.string() + ": missing (a data set folder holds an index.json, docs/SYNTH.md)");
  const nlohmann::json index = nlohmann::json::parse(in, nullptr, false);
  if (!index.is_object() || !index.contains("sequences") || !index["sequences"].is_array())
    throw InputError(index_path.string() + ": expected an object with a \"sequences\" array");
  std::vector<Entry> entries;
  for (const nlohmann::json& s : index["sequences"]) {
    if (!s.is_object() || !s.value("written", false)) continue;
    if (!s.contains("id") || !s["id"].is_string() || !s.contains("object") || !s["object"].is_string())
      throw InputError(index_path.string() + ": a written sequence needs string \"id\" and \"object\"");
    Entry e{s["id"].get<std::string>(), s["object"].get<std::string>(), s};
    for (const fs::path& p : {dir / (e.id + ".npz"), dir / (e.id + "_contact.npz"), dir / (e.id + "_affordance.npz"),
                              dir / "objects" / (e.object + ".obj")})
      if (!fs::is_regular_file(p)) throw InputError(p.string() + ": missing (named by " + index_path.string() + ")");
    entries.push_back(std::move(e));
  }
  if (entries.empty()) throw InputError(index_path.string() + ": no written sequence");
  return entries;
}

void run_training_data(const TrainingDataArgs& a) {
  const fs::path dir(a.data);
  if (!fs::is_directory(dir)) throw InputError("--data: " + a.data + " is not a folder");
  check_input(a.body_model, "--body-model", {".npz"});
  check_input(a.halpe_regressor, "--halpe-regressor", {".npy"});
  check_input(a.bps_basis, "--bps-basis", {".npy"});
  if (a.bps_points < 1 || a.bps_draws < 1) throw InputError("--bps-points and --bps-draws must be at least 1");
  const std::vector<Entry> entries = dataset_entries(dir);
  check_output_dir(a.out);

  const bool terminal = ::isatty(::fileno(stderr)) == 1;
  ProgressReporter reporter(terminal, a.quiet);
  std::unique_ptr<body::BodyModel> owned_body;
  std::unique_ptr<body::KeypointPlan> owned_halpe;
  if (!a.body_model.empty()) {
    owned_body = std::make_unique<body::BodyModel>(body::load_body_model(a.body_model));
    owned_halpe =
        std::make_unique<body::KeypointPlan>(body::load_halpe_plan(*owned_body, a.body_model, a.halpe_regressor));
  }
  const body::BodyModel& body = owned_body ? *owned_body : body::default_body_model();
  const body::KeypointPlan& halpe = owned_halpe ? *owned_halpe : body::default_halpe_plan();
  reporter.log("body model: " + (a.body_model.empty() ? std::string("the synthetic stand-in (not SMPL-X)") : a.body_model));

  Tensor basis;
  if (!a.bps_basis.empty()) {
    basis = geometry::load_bps_basis(a.bps_basis);
  } else {
    Rng rng(pipeline::kBpsBasisSeed);  // the engine's basis for weights that carry none
    basis = geometry::generate_bps_basis(a.bps_points, rng);
  }
  wf::write_npy((fs::path(a.out) / "bps_basis.npy").string(), wf::NpyArray::from_tensor(basis));

  const int64_t n = int64_t(entries.size());
  std::atomic<int64_t> done{0};
  std::mutex mutex;
  std::string error;
  if (a.threads > 0) omp_set_num_threads(a.threads);
#pragma omp parallel for schedule(dynamic, 1)
  for (int64_t i = 0; i < n; ++i) {
    {
      std::lock_guard<std::mutex> lock(mutex);
      if (!error.empty()) continue;
    }
    const Entry& e = entries[size_t(i)];
    try {
      const output::MotionFile motion = output::read_motion_npz((dir / (e.id + ".npz")).string());
      const metrics::ContactLabels contacts = metrics::read_gt_contact_npz((dir / (e.id + "_contact.npz")).string());
      const synth::AffordanceSamples affordance =
          synth::read_affordance_samples((dir / (e.id + "_affordance.npz")).string());
      const geometry::LoadedMesh mesh = geometry::load_mesh((dir / "objects" / (e.object + ".obj")).string());
      synth::TrainingArrayOptions options;
      options.bps_draws = a.bps_draws;
      options.seed = a.seed ^ (0x9e3779b97f4a7c15ull * uint64_t(i + 1));
      const auto arrays = synth::training_arrays(motion, contacts, affordance, mesh.mesh, body, halpe, basis, options);
      wf::write_npz((fs::path(a.out) / (e.id + ".npz")).string(), arrays);
    } catch (const std::exception& ex) {
      std::lock_guard<std::mutex> lock(mutex);
      if (error.empty()) error = e.id + ": " + ex.what();
      continue;
    }
    const int64_t d = ++done;
    std::lock_guard<std::mutex> lock(mutex);
    reporter.update(Progress{"training-data", int(d), int(n), ""});
  }
  reporter.finish();
  if (!error.empty()) throw InputError(error);

  nlohmann::json index = {{"source", fs::absolute(dir).lexically_normal().filename().string()},
                          {"bps_basis", "bps_basis.npy"},
                          {"bps_draws", a.bps_draws},
                          {"body_model", a.body_model.empty() ? "synthetic stand-in" : fs::path(a.body_model).filename().string()},
                          {"sequences", nlohmann::json::array()}};
  for (const Entry& e : entries) {
    nlohmann::json s = {{"id", e.id}, {"file", e.id + ".npz"}, {"object", e.object}};
    for (const char* key : {"split", "motion_type", "object_kind", "object_mass_kg", "phases"})
      if (e.record.contains(key)) s[key] = e.record[key];
    index["sequences"].push_back(s);
  }
  const std::string text = index.dump(1);
  output::write_file_atomically((fs::path(a.out) / "index.json").string(),
                                std::vector<uint8_t>(text.begin(), text.end()));
  std::printf("wrote %lld sequences of training arrays to %s\n", static_cast<long long>(n), a.out.c_str());
}

}  // namespace

void add_training_data_command(CLI::App& app) {
  CLI::App* cmd = app.add_subcommand(
      "training-data",
      "Turn a data set (stacom synth's layout) into the arrays the training scripts read: per sequence x (T,2,235), "
      "object poses, surface samples, BPS and contacts (docs/TRAINING.md)");
  auto a = std::make_shared<TrainingDataArgs>();
  cmd->add_option("--data", a->data, "the data set folder (index.json, <id>.npz, <id>_contact.npz, <id>_affordance.npz, objects/)")
      ->required();
  cmd->add_option("--out", a->out, "the output folder")->required();
  cmd->add_option("--body-model", a->body_model, "SMPL-X .npz the data set was made with (default: the synthetic stand-in)");
  cmd->add_option("--halpe-regressor", a->halpe_regressor, "its Halpe-26 regressor (default: beside --body-model)");
  cmd->add_option("--bps-basis", a->bps_basis, "(N, 3) .npy basis (default: the engine's, --bps-points of seed 42)");
  cmd->add_option("--bps-points", a->bps_points, "basis points when --bps-basis is not given")->capture_default_str();
  cmd->add_option("--bps-draws", a->bps_draws, "BPS features per sequence from fresh surface samples")->capture_default_str();
  cmd->add_option("--seed", a->seed, "seed of the BPS surface samples")->capture_default_str();
  cmd->add_option("--threads", a->threads, "worker threads (0 = all cores; the files do not depend on it)");
  cmd->add_flag("--quiet", a->quiet, "print nothing but errors and the result");
  cmd->callback([a] { run_training_data(*a); });
}

}  // namespace stacom::cli
