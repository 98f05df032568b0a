// tools/cli/synth.cpp — `stacom synth`, two modes:
//   - a data set (--count, --out): procedural two-person carrying sequences (engine/synth) on the body model,
//     written as the files of engine/synth/dataset.h with index.json. Candidates are made in parallel and are
//     independent: the same seed gives the same files at any thread count, and --shard i/n makes every n-th
//     candidate from i so that processes or cluster array jobs split a job without coordination. Candidates
//     that break a quality bound are not written; index.json and the summary say why.
//   - the procedural baseline (--obj-mesh, --obj-traj, [--contacts-file], --output-dir): one sequence for a given
//     object and trajectory (engine/synth/baseline.h), written as `stacom generate` writes its outputs
//     (motion.npz, scene.glb, preview.png); one that cannot be carried or breaks a bound is an input error.
#include <omp.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <memory>
#include <string>

#include <nlohmann/json.hpp>

#include "engine/body/body_model.h"
#include "engine/body/synthetic_body.h"
#include "engine/errors.h"
#include "engine/geometry/mesh.h"
#include "engine/output/atomic_file.h"
#include "engine/pipeline/pipeline.h"
#include "engine/stacom.h"
#include "engine/synth/baseline.h"
#include "engine/synth/dataset.h"
#include "tools/cli/commands.h"
#include "tools/cli/input_checks.h"
#include "tools/cli/progress.h"

namespace stacom::cli {

namespace fs = std::filesystem;

namespace {

struct SynthArgs {
  synth::DatasetJob job;
  std::string split = "train", shard = "0/1", out, body_model;
  ObjectFiles files;                      // the baseline's object, trajectory and contacts
  std::vector<std::string> mesh_objects;  // a data set of these meshes instead of the catalogue
  std::string output_dir;
  int threads = 0;
  bool quiet = false, report = false, json = false, strict = false, previews = false;
  bool dataset_flags = false;  // --count, --split, --shard, --frames or --out was given
};

// What kind of reason a rejection is: its text up to a colon, else up to its first figure.
std::string reason_category(const std::string& why) {
  std::string head = why.substr(0, std::min(why.find(':'), why.find_first_of("-0123456789")));
  while (!head.empty() && head.back() == ' ') head.pop_back();
  return head;
}

// The quality report on stdout: each bound, and over the written sequences the worst and the mean figure; then the
// rejected candidates by reason.
void print_report(const std::vector<nlohmann::json>& entries, int64_t written,
                  const std::map<std::string, int64_t>& reasons) {
  const synth::QualityBounds bounds;
  struct Row {
    const char* name;
    const char* key;
    const char* unit;
    double bound;
    bool at_least;  // the bound is a minimum (clearance), else a maximum
  };
  const Row rows[] = {
      {"hand drift (contact frames)", "hand_drift_max_m", "m", bounds.hand_drift, false},
      {"hand penetration", "hand_penetration_max_m", "m", bounds.hand_penetration, false},
      {"body penetration (not hands)", "body_penetration_max_m", "m", bounds.body_penetration, false},
      {"floor penetration", "floor_penetration_max_m", "m", bounds.floor_penetration, false},
      {"foot sliding (planted)", "foot_sliding_m_per_s", "m/s", bounds.foot_sliding, false},
      {"limb clearance (two people)", "limb_clearance_min_m", "m", bounds.body_gap, true},
      {"joint limit excess", "joint_limit_excess_rad", "rad", 0.0, false},
      {"joint acceleration (jitter)", "joint_acceleration_max_m_per_s2", "m/s2", bounds.joint_acceleration, false}};
  std::printf("quality of the %lld written sequences (the same metric code as stacom eval)\n",
              static_cast<long long>(written));
  std::printf("  %-28s %-5s %11s %10s %10s\n", "figure", "unit", "bound", "worst", "mean");
  for (const Row& r : rows) {
    double worst = r.at_least ? 1e300 : 0, sum = 0;
    int64_t count = 0;
    for (const nlohmann::json& e : entries) {
      if (!e["written"].get<bool>()) continue;
      const double v = e["quality"][r.key].is_number() ? e["quality"][r.key].get<double>() : NAN;
      if (!std::isfinite(v)) continue;
      worst = r.at_least ? std::min(worst, v) : std::max(worst, v);
      sum += v;
      ++count;
    }
    std::printf("  %-28s %-5s %s%9.4f %10.4f %10.4f\n", r.name, r.unit, r.at_least ? ">=" : "<=", r.bound,
                count ? worst : NAN, count ? sum / double(count) : NAN);
  }
  int64_t rejected = 0;
  for (const auto& [why, count] : reasons) rejected += count;
  std::printf("rejected %lld candidates (not written)\n", static_cast<long long>(rejected));
  std::vector<std::pair<int64_t, std::string>> sorted;
  for (const auto& [why, count] : reasons) sorted.push_back({count, why});
  std::sort(sorted.begin(), sorted.end(), [](const auto& x, const auto& y) { return x.first > y.first; });
  for (const auto& [count, why] : sorted) std::printf("  %6lld  %s\n", static_cast<long long>(count), why.c_str());
}

// --body-model's model, or null for the synthetic stand-in; says which.
std::unique_ptr<body::BodyModel> load_body(const std::string& path, ProgressReporter& reporter) {
  reporter.log("body model: " + (path.empty() ? std::string("the synthetic stand-in (not SMPL-X)") : path));
  return path.empty() ? nullptr : std::make_unique<body::BodyModel>(body::load_body_model(path));
}

// A sequence as a generation, for the output writers (motion.npz, scene.glb, preview.png).
Generation generation_of(const synth::Sequence& q) {
  Generation g;
  g.motion = q.motion;
  g.rotations = q.rotations;
  g.real_frames = q.poses.dim(0);
  return g;
}

// The procedural baseline for one given object and trajectory.
void run_baseline(SynthArgs& a) {
  if (a.dataset_flags)
    throw InputError(
        "--count, --split, --shard, --frames and --out make a data set; with --obj-mesh/--obj-traj "
        "give --output-dir");
  if (a.files.mesh.empty() || a.files.trajectory.empty())
    throw InputError("the baseline needs both --obj-mesh and --obj-traj");
  if (!a.files.affordance.empty()) throw InputError("--affordance: not used by synth");
  check_input(a.files.mesh, "--obj-mesh", {".obj", ".gltf", ".glb"});
  check_input(a.files.trajectory, "--obj-traj", {".npy", ".npz"});
  check_input(a.files.contacts, "--contacts-file", {".npz"});
  check_input(a.body_model, "--body-model", {".npz"});
  if (a.output_dir.empty()) a.output_dir = "stacom-output";
  if (a.threads < 0) throw InputError("--threads: expected >= 0 (0 = all cores)");
  if (a.threads > 0) omp_set_num_threads(a.threads);
  check_output_dir(a.output_dir);

  const bool terminal = ::isatty(::fileno(stderr)) == 1;
  ProgressReporter reporter(terminal, a.quiet);
  const ObjectInput object = load_object(a.files);
  for (const std::string& n : object.notes) reporter.log(n);
  for (uint8_t v : object.frame_valid)
    if (!v)
      throw InputError("--obj-traj: the trajectory has all-zero (padding) frames; synth needs every frame's pose");
  const std::unique_ptr<body::BodyModel> loaded = load_body(a.body_model, reporter);
  const body::BodyModel& body = loaded ? *loaded : body::default_body_model();

  synth::BaselineInput input;
  input.name = fs::path(a.files.mesh).stem().string();
  input.mesh = object.mesh;
  input.poses = object.poses;
  input.contact_points = object.contact_points;
  input.contact_valid = object.contact_valid;
  reporter.update(Progress{"synth", 0, 1});
  synth::SequenceOptions options;
  options.finish_unreachable = true;  // a grasp out of reach in some frames is reported, not refused (--strict)
  const synth::Sequence q = synth::baseline_sequence(body, input, a.job.seed, options);
  reporter.update(Progress{"synth", 1, 1});
  reporter.finish();
  for (const std::string& w : q.warnings) reporter.log("warning: " + w);
  if (!q.rejected.empty() && q.quality.rejected.empty())
    throw InputError("this object and trajectory cannot be carried: " + q.rejected);
  if (!q.quality.rejected.empty()) {
    if (a.strict) throw InputError("the sequence breaks a quality bound (--strict): " + q.quality.rejected);
    reporter.log("warning: the sequence breaks a quality bound: " + q.quality.rejected +
                 " (written all the same; --strict refuses it)");
  }

  Generation g = generation_of(q);
  const nlohmann::json meta = {{"source", "stacom synth (procedural baseline)"},
                               {"seed", a.job.seed},
                               {"object", input.name},
                               {"contacts", a.files.contacts.empty() ? "generated" : "file"},
                               {"quality_bound_broken", q.quality.rejected},
                               {"fps", 30},
                               {"hand_order", "left, right"},
                               {"quality", synth::quality_json(q.quality)}};
  g.motion.meta_json = meta.dump();
  pipeline::write_generation_outputs(body, g, object, a.output_dir);
  char line[200];
  std::snprintf(line, sizeof line, "wrote %s/{motion.npz, scene.glb, preview.png} in %s (hand drift max %.4f m)",
                a.output_dir.c_str(), format_duration(reporter.elapsed_seconds()).c_str(), q.quality.hand_drift_max);
  reporter.log(line);
  if (a.json)
    std::printf("%s\n", nlohmann::json({{"status", "ok"},
                                        {"output_dir", a.output_dir},
                                        {"files", {"motion.npz", "scene.glb", "preview.png"}},
                                        {"frames", g.real_frames},
                                        {"quality_bound_broken", q.quality.rejected},
                                        {"quality", synth::quality_json(q.quality)}})
                            .dump()
                            .c_str());
}

void parse_shard(const std::string& text, synth::DatasetJob& job) {
  const Shard s = cli::parse_shard(text);
  job.shard = s.index;
  job.shards = s.count;
}

void run_synth(SynthArgs& a) {
  if (!a.mesh_objects.empty() && (!a.files.mesh.empty() || !a.files.trajectory.empty()))
    throw InputError(
        "--mesh-objects makes a data set of given meshes; --obj-mesh/--obj-traj make one baseline sequence");
  if (!a.files.mesh.empty() || !a.files.trajectory.empty() || !a.files.contacts.empty() || !a.output_dir.empty())
    return run_baseline(a);
  if (a.out.empty()) throw InputError("--out: give the data set's folder (or --obj-mesh/--obj-traj for one sequence)");
  if (a.job.count < 1 || a.job.count > 10'000'000) throw InputError("--count: expected 1..10000000 candidates");
  if (a.job.frames < 128 || a.job.frames > 100'000) throw InputError("--frames: expected 128..100000 frames");
  a.job.split = a.split == "test" ? synth::Split::Test : synth::Split::Train;
  parse_shard(a.shard, a.job);
  if (a.threads < 0) throw InputError("--threads: expected >= 0 (0 = all cores)");
  if (a.threads > 0) omp_set_num_threads(a.threads);
  std::error_code ec;
  fs::create_directories(a.out, ec);
  if (ec || !fs::is_directory(a.out)) throw OutputError(a.out + ": cannot create the output folder");

  const bool terminal = ::isatty(::fileno(stderr)) == 1;
  ProgressReporter reporter(terminal, a.quiet);
  const std::unique_ptr<body::BodyModel> loaded = load_body(a.body_model, reporter);
  const body::BodyModel& body = loaded ? *loaded : body::default_body_model();

  // Given meshes replace the catalogue: candidate c carries mesh c mod M (all of them in the requested split).
  std::vector<synth::SynthObject> given;
  for (const std::string& path : a.mesh_objects) {
    check_input(path, "--mesh-objects", {".obj", ".gltf", ".glb"});
    geometry::LoadOptions load;
    load.scale = a.files.mesh_scale;
    geometry::LoadedMesh m = geometry::load_mesh(path, load);
    for (const std::string& w : m.warnings) reporter.log("warning: " + w);
    try {
      given.push_back(synth::mesh_object(m.mesh, fs::path(path).stem().string()));
    } catch (const std::invalid_argument& e) {
      throw InputError(std::string("--mesh-objects: ") + e.what());
    }
    reporter.log("object: " + path + " as " + given.back().id);
  }
  const std::vector<synth::Candidate> candidates = synth::job_candidates(a.job);
  const int64_t n = int64_t(candidates.size());
  std::vector<nlohmann::json> entries(static_cast<size_t>(n));
  synth::SequenceOptions options;
  options.frames = a.job.frames;
  int done = 0;
  std::string failure;
#pragma omp parallel for schedule(dynamic, 1)
  for (int64_t k = 0; k < n; ++k) {
    const synth::Candidate& c = candidates[size_t(k)];
    try {
      const synth::Sequence s = synth::make_sequence(
          body,
          given.empty() ? synth::catalogue_object(a.job.seed, c.object_index) : given[size_t(c.number) % given.size()],
          c.type, a.job.seed, c.number, options);
      entries[size_t(k)] =
          s.rejected.empty() ? synth::write_sequence(a.out, s, a.job, c) : synth::rejected_entry(s, a.job, c);
      if (a.previews && s.rejected.empty()) {
        ObjectInput object;
        object.name = s.object.id;
        object.mesh = s.object.mesh;
        const std::string name = entries[size_t(k)]["id"].get<std::string>() + "_preview.png";
        // Seen from the side of the carrying axis at the first frame, turned 35° towards its +x end.
        const float* m = s.poses.data();
        const double azimuth = std::atan2(-double(m[8]), double(m[0])) * 180 / 3.14159265358979323846 + 35;
        pipeline::write_generation_preview(body, generation_of(s), object, (fs::path(a.out) / name).string(), azimuth);
        entries[size_t(k)]["files"].push_back(name);
      }
    } catch (const std::exception& e) {
#pragma omp critical(synth_failure)
      if (failure.empty()) failure = e.what();
    }
#pragma omp critical(synth_progress)
    reporter.update(Progress{"synth", ++done, int(n)});
  }
  reporter.finish();
  if (!failure.empty()) throw OutputError(failure);

  nlohmann::json index = {{"source", "stacom synth"}, {"seed", a.job.seed}, {"split", a.split},
                          {"count", a.job.count},     {"shard", a.shard},   {"frames", a.job.frames},
                          {"sequences", entries}};
  const std::string index_name =
      a.job.shards > 1 ? "index_shard" + std::to_string(a.job.shard) + ".json" : "index.json";
  const std::string text = index.dump(1);
  output::write_file_atomically((fs::path(a.out) / index_name).string(),
                                std::vector<uint8_t>(text.begin(), text.end()));

  int64_t written = 0;
  std::map<std::string, int64_t> reasons;
  double drift = 0, sliding = 0;
  for (const nlohmann::json& e : entries) {
    if (e["written"].get<bool>()) {
      ++written;
      drift = std::max(drift, e["quality"]["hand_drift_max_m"].get<double>());
      sliding = std::max(sliding, e["quality"]["foot_sliding_m_per_s"].get<double>());
    } else {
      ++reasons[reason_category(e["rejected"].get<std::string>())];
    }
  }
  char line[200];
  std::snprintf(line, sizeof line,
                "wrote %lld of %lld candidates to %s in %s (max hand drift %.3f m, max foot sliding %.3f m/s)",
                static_cast<long long>(written), static_cast<long long>(n), a.out.c_str(),
                format_duration(reporter.elapsed_seconds()).c_str(), drift, sliding);
  reporter.log(line);
  if (a.report) print_report(entries, written, reasons);
}

}  // namespace

void add_synth_command(CLI::App& app) {
  CLI::App* c = app.add_subcommand(
      "synth",
      "Procedural two-person carrying motions (engine/synth, docs/SYNTH.md): a data set (--count, --out), or the "
      "procedural baseline for a given object and trajectory (--obj-mesh, --obj-traj, --output-dir)");
  auto a = std::make_shared<SynthArgs>();
  c->add_option("--count", a->job.count,
                "candidate sequences to make (those that break a quality bound are not written)")
      ->capture_default_str();
  c->add_option("--seed", a->job.seed, "data set seed (objects, plans, shapes)")->capture_default_str();
  c->add_option("--split", a->split, "train or test: the split is by object, one in five held out")
      ->check(CLI::IsMember({"train", "test"}))
      ->capture_default_str();
  c->add_option("--out", a->out, "the data set's output folder");
  c->add_option("--frames", a->job.frames, "frames per sequence (30 fps, >= 128)")->capture_default_str();
  c->add_option("--shard", a->shard, "i/n: make every n-th candidate from i (index_shard<i>.json)")
      ->capture_default_str();
  c->add_option("--body-model", a->body_model, "SMPL-X .npz (default: the synthetic stand-in body)");
  c->add_option("--threads", a->threads, "worker threads (0 = all cores; the files do not depend on it)")
      ->capture_default_str();
  c->add_flag("--report", a->report,
              "print a quality report on stdout: each bound with the worst and mean figure of the written sequences, "
              "and the rejected candidates by reason");
  c->add_flag("--previews", a->previews, "also write <id>_preview.png, a contact sheet of each written sequence");
  c->add_flag("--quiet", a->quiet, "print nothing but errors");
  c->add_option("--mesh-objects", a->mesh_objects,
                "data set: these meshes (.obj, .gltf, .glb; Y up, metres after --obj-scale) instead of the catalogue, "
                "one per candidate in turn, all in --split")
      ->delimiter(',');
  c->add_option("--obj-mesh", a->files.mesh, "baseline: the object mesh (.obj, .gltf, .glb), metres after --obj-scale");
  c->add_option("--obj-scale", a->files.mesh_scale,
                "mesh coordinates × S (--obj-mesh and --mesh-objects; 0.01 for centimetres)")
      ->capture_default_str();
  c->add_option("--obj-traj", a->files.trajectory, "baseline: object poses (T, 4, 4) or (T, 16), .npy/.npz");
  c->add_option("--contacts-file", a->files.contacts,
                "baseline: hand contacts in the gt_contact.npz layout (default: the generator's grasps)");
  c->add_option("--output-dir", a->output_dir, "baseline: where motion.npz, scene.glb and preview.png go");
  c->add_flag("--json", a->json, "baseline: print a JSON summary on stdout");
  c->add_flag("--strict", a->strict, "baseline: refuse a sequence that breaks a quality bound (exit 3)");
  c->callback([a, c] {
    for (const char* flag : {"--count", "--split", "--shard", "--frames", "--out"})
      a->dataset_flags = a->dataset_flags || c->count(flag) > 0;
    run_synth(*a);
  });
}

}  // namespace stacom::cli
