// tools/cli/eval.cpp — `stacom eval`: the metrics of docs/ARCHITECTURE.md §5b between a generated motion.npz and a
// ground truth (a motion.npz, or the release's gt_contact.npz for contacts only), printed as a table or
// as one JSON object. The work is engine/metrics/evaluate.h; this file loads the inputs and formats.
//
// A metric whose inputs are missing is listed under "skipped" with the reason (exit 0); a malformed or
// missing input file is an error (one line, exit 3), as everywhere in the tool.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "engine/body/synthetic_body.h"
#include "engine/errors.h"
#include "engine/geometry/mesh.h"
#include "engine/metrics/evaluate.h"
#include "engine/metrics/motion_features.h"
#include "engine/models/default_models.h"
#include "engine/output/motion_npz.h"
#include "engine/stability/physical_check.h"
#include "engine/stability/stage.h"
#include "tools/cli/commands.h"
#include "weights_format/npy.h"

namespace stacom::cli {

namespace {

namespace fs = std::filesystem;

struct EvalArgs {
  std::string generated, ground_truth, object, body_model;
  double obj_scale = 1.0;
  double floor_height = 0.0;
  bool json = false;
  bool physics = false;      // the physical check (engine/stability/physical_check.h)
  double object_mass = 5.0;  // kg, for --physics
  std::string physics_collision = "hull";
  std::string physics_root = "kinematic";
  std::vector<std::string> fid_reference, fid_generated;  // motion.npz files or folders
  std::string fid_features;                               // weights; empty: the embedded default
};

// The motion.npz files a --fid-* argument names: a file itself; a data set folder (index.json): its written
// sequences' <id>.npz; any other folder: every motion.npz below it, in path order.
std::vector<std::string> motion_files(const std::string& path, const char* option) {
  std::error_code ec;
  if (fs::is_regular_file(path, ec)) return {path};
  if (!fs::is_directory(path, ec)) throw wf::FormatError(path, "file", std::string(option) + ": does not exist");
  std::vector<std::string> files;
  const fs::path index = fs::path(path) / "index.json";
  if (fs::is_regular_file(index, ec)) {
    std::ifstream in(index);
    const nlohmann::json j = nlohmann::json::parse(in, nullptr, false);
    if (!j.is_object() || !j.contains("sequences") || !j["sequences"].is_array())
      throw wf::FormatError(index.string(), "sequences", "expected a data set index (docs/SYNTH.md)");
    for (const nlohmann::json& s : j["sequences"])
      if (s.is_object() && s.value("written", false) && s.contains("id") && s["id"].is_string())
        files.push_back((fs::path(path) / (s["id"].get<std::string>() + ".npz")).string());
  } else {
    for (const fs::directory_entry& e : fs::recursive_directory_iterator(path))
      if (e.is_regular_file() && e.path().filename() == "motion.npz") files.push_back(e.path().string());
    std::sort(files.begin(), files.end());
  }
  if (files.empty()) throw wf::FormatError(path, "file", std::string(option) + ": holds no motion.npz");
  return files;
}

// The physical check's figures as metrics of the report (sample 0).
physics::TrackingReport add_physical_check(const EvalArgs& a, const body::BodyModel& model,
                                           const output::MotionFile& motion, const geometry::TriMesh& object,
                                           metrics::EvalReport& report) {
  stability::PhysicalCheckOptions options;
  options.object_mass = a.object_mass;
  options.trimesh = a.physics_collision == "trimesh";
  if (a.physics_root == "residual") {
    options.tracking.residual_root = stability::kResidualRootStiffness * options.tracking.gain_scale;
    options.tracking.residual_damping = stability::kResidualRootDamping * options.tracking.gain_scale;
  }
  const physics::TrackingReport r = stability::physical_check(model, motion, object, options);
  const std::string frames = std::to_string(r.frames.size()) + " frames simulated (sample 0)";
  char held[96];
  std::snprintf(held, sizeof held, "within %.0f cm and %.0f deg of the trajectory; %s",
                100 * options.tracking.held_distance, options.tracking.held_angle * 180 / 3.14159265358979323846,
                frames.c_str());
  report.values.push_back({"physics_object_held", "physics: object held", r.held_share, "share", held});
  report.values.push_back({"physics_position_error", "physics: object drift", r.mean_position_error, "m",
                           "mean; max " + std::to_string(r.max_position_error) + " m"});
  report.values.push_back({"physics_rotation_error", "physics: object rotation", r.mean_angle_error, "rad", "mean"});
  report.values.push_back({"physics_penetration", "physics: hand-object depth", r.max_depth, "m",
                           "deepest contact of the object with a person"});
  report.values.push_back({"physics_force_balance", "physics: force balance", r.mean_force_balance, "g",
                           "|f_contacts + M g - M a| / (M |g|), mean"});
  if (!r.failure.empty()) report.notes.push_back("physics: the simulation blew up at " + r.failure);
  report.notes.push_back("physics: humanoids from the body model, PD-tracked with kinematic roots; object " +
                         std::to_string(options.object_mass) + " kg, free, colliding with its " +
                         (options.trimesh ? "mesh" : "convex hull"));
  return r;
}

void require_npz(const std::string& path, const char* option) {
  std::error_code ec;
  if (!fs::exists(path, ec)) throw wf::FormatError(path, "file", "does not exist");
  if (fs::path(path).extension() != ".npz")
    throw wf::FormatError(path, "file", std::string(option) + " expects an .npz file");
}

nlohmann::json number_or_null(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); }

void print_json(const EvalArgs& a, const std::string& truth_kind, const std::string& body_name,
                const metrics::EvalReport& r, const physics::TrackingReport* physical) {
  nlohmann::json j;
  j["generated"] = a.generated;
  j["ground_truth"] = a.ground_truth.empty() ? nlohmann::json(nullptr) : nlohmann::json(a.ground_truth);
  j["ground_truth_kind"] = truth_kind.empty() ? nlohmann::json(nullptr) : nlohmann::json(truth_kind);
  j["object"] = a.object.empty() ? nlohmann::json(nullptr) : nlohmann::json(a.object);
  j["body_model"] = body_name;
  j["samples"] = r.samples;
  j["frames"] = r.frames;
  j["valid_frames"] = r.valid_frames;
  j["compared_frames"] = r.compared_frames;
  nlohmann::json values = nlohmann::json::object(), units = nlohmann::json::object(),
                 details = nlohmann::json::object();
  for (const metrics::MetricValue& v : r.values) {
    values[v.key] = number_or_null(v.value);
    units[v.key] = v.unit;
    if (!v.detail.empty()) details[v.key] = v.detail;
  }
  j["metrics"] = values;
  j["units"] = units;
  j["details"] = details;
  if (physical) {  // the physical check per frame (frames 1 … T − 1 of sample 0)
    nlohmann::json frames = nlohmann::json::array();
    for (size_t k = 0; k < physical->frames.size(); ++k) {
      const physics::TrackingFrame& f = physical->frames[k];
      frames.push_back({{"frame", k + 1},
                        {"position_error", f.position_error},
                        {"rotation_error", f.angle_error},
                        {"held", f.held},
                        {"penetration", f.depth},
                        {"force_balance", number_or_null(f.force_balance)}});
    }
    j["physics_frames"] = frames;
  }
  if (r.find("contact_accuracy"))
    j["contact_counts"] = {{"true_positive", r.contact.true_positive},
                           {"false_positive", r.contact.false_positive},
                           {"true_negative", r.contact.true_negative},
                           {"false_negative", r.contact.false_negative}};
  if (!r.joins.empty()) {
    nlohmann::json joins = nlohmann::json::array();
    for (const metrics::JoinMeasure& m : r.joins)
      joins.push_back({{"first_frame", m.span.first},
                       {"last_frame", m.span.last},
                       {"position_ratio", number_or_null(m.position_ratio)},
                       {"velocity_ratio", number_or_null(m.velocity_ratio)}});
    j["joins"] = joins;
  }
  nlohmann::json skipped = nlohmann::json::array();
  for (const metrics::SkippedMetric& s : r.skipped) skipped.push_back({{"metric", s.metric}, {"reason", s.reason}});
  j["skipped"] = skipped;
  j["notes"] = r.notes;
  std::printf("%s\n", j.dump().c_str());
}

void print_table(const EvalArgs& a, const std::string& truth_kind, const std::string& body_name,
                 const metrics::EvalReport& r) {
  std::printf("generated:    %s (%lld samples x %lld frames, %lld valid)\n", a.generated.c_str(),
              static_cast<long long>(r.samples), static_cast<long long>(r.frames),
              static_cast<long long>(r.valid_frames));
  if (!a.ground_truth.empty())
    std::printf("ground truth: %s (%s; %lld frames compared)\n", a.ground_truth.c_str(), truth_kind.c_str(),
                static_cast<long long>(r.compared_frames));
  else
    std::printf("ground truth: none\n");
  if (a.object.empty())
    std::printf("object:       none\n");
  else
    std::printf("object:       %s (scale %g)\n", a.object.c_str(), a.obj_scale);
  std::printf("body model:   %s\n\n", body_name.c_str());
  std::printf("%-26s %12s  %-5s  %s\n", "metric", "value", "unit", "detail");
  for (const metrics::MetricValue& v : r.values) {
    char value[32];
    if (std::isfinite(v.value))
      std::snprintf(value, sizeof value, "%.6g", v.value);
    else
      std::snprintf(value, sizeof value, "n/a");
    std::printf("%-26s %12s  %-5s  %s\n", v.label.c_str(), value, v.unit.c_str(), v.detail.c_str());
  }
  if (!r.joins.empty()) {
    std::printf("\njoins (frames where one window passes to the next; ratio 1 = as inside windows):\n");
    for (const metrics::JoinMeasure& m : r.joins)
      std::printf("  frames %5lld-%-5lld  position %.3g  velocity %.3g\n", static_cast<long long>(m.span.first),
                  static_cast<long long>(m.span.last), m.position_ratio, m.velocity_ratio);
  }
  if (!r.skipped.empty()) {
    std::printf("\nskipped:\n");
    for (const metrics::SkippedMetric& s : r.skipped) std::printf("  %-12s %s\n", s.metric.c_str(), s.reason.c_str());
  }
  if (!r.notes.empty()) {
    std::printf("\nnotes:\n");
    for (const std::string& n : r.notes) std::printf("  %s\n", n.c_str());
  }
}

void run_eval(const EvalArgs& a) {
  require_npz(a.generated, "--generated");
  const output::MotionFile generated = output::read_motion_npz(a.generated);

  std::optional<output::MotionFile> truth;
  std::optional<metrics::ContactLabels> truth_contacts;
  std::string truth_kind;
  if (!a.ground_truth.empty()) {
    require_npz(a.ground_truth, "--ground-truth");
    if (metrics::looks_like_gt_contact_npz(a.ground_truth)) {
      truth_contacts = metrics::read_gt_contact_npz(a.ground_truth);
      truth_kind = "gt_contact.npz: contacts only";
    } else {
      truth = output::read_motion_npz(a.ground_truth);
      truth_kind = "motion.npz: bodies and contacts";
    }
  }

  std::optional<geometry::LoadedMesh> object;
  if (!a.object.empty()) {
    geometry::LoadOptions lo;
    lo.scale = a.obj_scale;
    object = geometry::load_mesh(a.object, lo);
  }

  std::optional<body::BodyModel> loaded_body;
  std::string body_name = "synthetic stand-in body (not SMPL-X: --body-model SMPLX_NEUTRAL.npz for real results)";
  if (!a.body_model.empty()) {
    loaded_body = body::load_body_model(a.body_model);
    body_name = a.body_model;
  }

  metrics::EvalInputs in;
  in.generated = &generated;
  in.truth = truth ? &*truth : nullptr;
  in.truth_contacts = truth_contacts ? &*truth_contacts : nullptr;
  in.object = object ? &object->mesh : nullptr;
  in.body = loaded_body ? &*loaded_body : &body::default_body_model();
  std::vector<output::MotionFile> fid_reference, fid_generated;
  std::optional<metrics::LearnedMotionFeatures> features;
  if (!a.fid_reference.empty()) {
    for (const std::string& p : a.fid_reference)
      for (const std::string& f : motion_files(p, "--fid-reference")) fid_reference.push_back(output::read_motion_npz(f));
    for (const std::string& p : a.fid_generated)
      for (const std::string& f : motion_files(p, "--fid-generated")) fid_generated.push_back(output::read_motion_npz(f));
    features = a.fid_features.empty()
                   ? metrics::LearnedMotionFeatures::load(models::open_default_model(models::DefaultModel::MotionFeatures))
                   : metrics::LearnedMotionFeatures::load(a.fid_features);
    in.features = &*features;
    for (const output::MotionFile& m : fid_reference) in.fid_reference.push_back(&m);
    for (const output::MotionFile& m : fid_generated) in.fid_generated.push_back(&m);
  } else if (!a.fid_generated.empty() || !a.fid_features.empty()) {
    throw InputError("--fid-generated and --fid-features need --fid-reference");
  }
  metrics::EvalOptions options;
  options.foot.floor_height = a.floor_height;
  if (a.physics && !object) throw InputError("--physics needs --object (the mesh the people carry)");
  metrics::EvalReport report = metrics::evaluate(in, options);
  if (object)
    for (const std::string& w : object->warnings) report.notes.push_back(w);
  std::optional<physics::TrackingReport> physical;
  if (a.physics) physical = add_physical_check(a, *in.body, generated, object->mesh, report);

  if (a.json)
    print_json(a, truth_kind, body_name, report, physical ? &*physical : nullptr);
  else
    print_table(a, truth_kind, body_name, report);
}

}  // namespace

void add_eval_command(CLI::App& app) {
  CLI::App* cmd = app.add_subcommand(
      "eval",
      "Metrics of a generated motion.npz against a ground truth: contact accuracy/precision/recall/F1, "
      "penetration, IDF, hand drift, foot sliding, diversity, FID (docs/ARCHITECTURE.md §5b)");
  auto a = std::make_shared<EvalArgs>();
  cmd->add_option("--generated", a->generated, "the generated motion.npz")->required();
  cmd->add_option("--ground-truth", a->ground_truth,
                  "ground truth: a motion.npz (bodies and contacts) or the release's gt_contact.npz (contacts)");
  cmd->add_option("--object", a->object, "the object mesh (OBJ/GLB/glTF), in its own frame");
  cmd->add_option("--obj-scale", a->obj_scale, "multiplies the mesh's coordinates (0.01 for centimetre OBJs)")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--body-model", a->body_model,
                  "SMPL-X .npz used to pose the bodies (default: the synthetic stand-in body)");
  cmd->add_option("--floor-height", a->floor_height, "floor height (world Y) for foot sliding, metres (default 0)");
  cmd->add_option("--fid-reference", a->fid_reference,
                  "FID: reference motions (motion.npz files, data set folders, or folders searched for motion.npz)");
  cmd->add_option("--fid-generated", a->fid_generated,
                  "FID: more generated motions pooled with --generated's samples (files or folders)");
  cmd->add_option("--fid-features", a->fid_features,
                  "FID: the motion feature extractor's weights (default: the embedded models/default/motion_features.npz)");
  cmd->add_flag("--json", a->json, "print one JSON object instead of the table (with --physics: per frame too)");
  cmd->add_flag("--physics", a->physics,
                "also simulate the motion: people tracking it under PD, the object free; report whether it stays "
                "held (needs --object)");
  cmd->add_option("--physics-root", a->physics_root,
                  "the humanoids' roots for --physics: kinematic (following the motion) or residual (free, held by a "
                  "residual root force as stiff as the check's PD)")
      ->check(CLI::IsMember({"kinematic", "residual"}))
      ->capture_default_str();
  cmd->add_option("--physics-collision", a->physics_collision,
                  "the object's collision shape for --physics: hull (its convex hull) or trimesh (the mesh itself)")
      ->check(CLI::IsMember({"hull", "trimesh"}))
      ->capture_default_str();
  cmd->add_option("--object-mass", a->object_mass, "the object's mass for --physics, kg")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  cmd->callback([a] { run_eval(*a); });
}

}  // namespace stacom::cli
