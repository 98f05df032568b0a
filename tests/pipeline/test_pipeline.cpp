// tests/pipeline/test_pipeline.cpp — the generation pipeline through the public API (engine/stacom.h) with
// small reduced-size random weights: the embedded default scene and the affordance heuristic, identical bits
// with 1 and 2 threads, contact guidance pulling the wrists towards their contact points (on vs off, 200 vs
// 50), padded trajectories marked invalid, batch sample 0 = the same seed alone, the three outputs (glTF
// validator), all-or-nothing writing, and the real demo inputs of ../shared/data/stacom_test01.
#include <doctest/doctest.h>
#include <omp.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>

#include "engine/body/synthetic_body.h"
#include "engine/features/affordance_heuristic.h"
#include "engine/geometry/trajectory.h"
#include "engine/models/test_model_files.h"
#include "engine/output/motion_npz.h"
#include "engine/pipeline/default_scene.h"
#include "engine/stacom.h"
#include "tests/output/gltf_validator.h"
#include "tests/pipeline/reduced_weights.h"
#include "tests/test_support.h"
#include "weights_format/npy.h"

using namespace stacom;
namespace fs = std::filesystem;

namespace {

constexpr int kSteps = 5;

using test::reduced_engine;

GenerateOptions few_steps(uint64_t seed = 1) {
  GenerateOptions o;
  o.seed = seed;
  o.steps = kSteps;
  return o;
}

// The default box with contacts given: each person's hands on its side faces (x = ∓0.3) near the top, frames
// [30, 110) valid, in world coordinates through the box's poses.
ObjectInput box_with_contacts() {
  ObjectInput o = default_object();
  const int64_t T = o.poses.dim(0);
  o.contact_points = Tensor({T, 2, 2, 3});  // (T, person, hand [left, right], xyz)
  o.contact_valid = Tensor({T, 2, 2});
  const double local[2][2][3] = {{{-0.3, 0.1, 0.12}, {-0.3, 0.1, -0.12}}, {{0.3, 0.1, -0.12}, {0.3, 0.1, 0.12}}};
  for (int64_t t = 0; t < T; ++t) {
    const float* m = o.poses.data() + t * 16;
    for (int p = 0; p < 2; ++p)
      for (int h = 0; h < 2; ++h) {
        const double* q = local[p][h];
        for (int r = 0; r < 3; ++r)
          o.contact_points.at(t, p, h, r) =
              float(m[r * 4] * q[0] + m[r * 4 + 1] * q[1] + m[r * 4 + 2] * q[2] + m[r * 4 + 3]);
        o.contact_valid.at(t, p, h) = t >= 30 && t < 110 ? 1.f : 0.f;
      }
  }
  return o;
}

// Mean distance of the SMPL-X wrists (joints 20 left, 21 right) of sample 0 to their contact points, over the
// (frame, person, hand) entries whose contact is valid.
double mean_wrist_distance(const output::MotionFile& m) {
  const int64_t T = m.frames;
  double sum = 0;
  int64_t n = 0;
  for (int64_t p = 0; p < 2; ++p)
    for (int64_t t = 0; t < T; ++t)
      for (int64_t h = 0; h < 2; ++h) {
        if (m.contact_valid[size_t((t * 2 + p) * 2 + h)] < 0.5f) continue;
        const float* j = &m.joints[size_t(((p * T + t) * 55 + 20 + h) * 3)];
        const float* c = &m.contact_points[size_t(((t * 2 + p) * 2 + h) * 3)];
        sum += std::sqrt(double(j[0] - c[0]) * (j[0] - c[0]) + double(j[1] - c[1]) * (j[1] - c[1]) +
                         double(j[2] - c[2]) * (j[2] - c[2]));
        ++n;
      }
  return n ? sum / double(n) : -1.0;
}

bool same_bits(const std::vector<float>& a, const std::vector<float>& b) {
  return a.size() == b.size() &&
         std::equal(a.begin(), a.end(), b.begin(), [](float x, float y) { return std::memcmp(&x, &y, sizeof x) == 0; });
}

std::vector<std::string> folder_entries(const std::string& dir) {
  std::vector<std::string> names;
  if (!fs::exists(dir)) return names;
  for (const auto& e : fs::directory_iterator(dir)) names.push_back(e.path().filename().string());
  std::sort(names.begin(), names.end());
  return names;
}

}  // namespace

TEST_CASE("default scene: a watertight box and a valid lift-and-carry trajectory") {
  const ObjectInput o = default_object();
  CHECK(o.mesh.faces.size() == 192);
  CHECK(geometry::edge_report(o.mesh).watertight());
  REQUIRE(o.poses.shape() == Shape{128, 4, 4});
  std::vector<double> poses(o.poses.data(), o.poses.data() + o.poses.numel());
  const geometry::Trajectory t = geometry::validate_trajectory(poses.data(), 128, "default");
  CHECK(t.warnings.empty());
  CHECK(o.poses.at(0, 1, 3) == doctest::Approx(0.175));  // resting on the floor: centre at half the height
  CHECK(o.poses.at(47, 1, 3) == doctest::Approx(0.90));  // lifted
  CHECK(o.poses.at(127, 0, 3) == doctest::Approx(1.6));  // carried 1.6 m along +x
  CHECK(o.poses.at(0, 0, 3) == 0.f);
}

TEST_CASE("affordance heuristic: high on the side faces near the top, low at the bottom, never uniform") {
  // Points on the default box (object frame = world at rest): a side point near the top, one near the bottom,
  // a bottom-face point, a top-face point.
  Tensor points({4, 3}), normals({4, 3});
  const float p[4][3] = {{0.3f, 0.17f, 0.f}, {0.3f, -0.15f, 0.f}, {0.f, -0.175f, 0.f}, {0.f, 0.175f, 0.f}};
  const float n[4][3] = {{1, 0, 0}, {1, 0, 0}, {0, -1, 0}, {0, 1, 0}};
  for (int i = 0; i < 4; ++i)
    for (int c = 0; c < 3; ++c) {
      points.at(i, c) = p[i][c];
      normals.at(i, c) = n[i][c];
    }
  const Tensor a = features::heuristic_affordance(points, normals, pipeline::lift_and_carry_trajectory());
  CHECK(a.at(0) > 0.9f);
  CHECK(a.at(1) == doctest::Approx(0.05f));
  CHECK(a.at(2) == doctest::Approx(0.05f));
  CHECK(a.at(3) == doctest::Approx(0.05f));
  // Tilted 90° about z, the object-frame "up" becomes the x axis: the +x face is now the top, low score.
  Tensor tilted({1, 4, 4});
  const float m[16] = {0, -1, 0, 0, 1, 0, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
  std::copy(m, m + 16, tilted.data());
  CHECK(features::heuristic_affordance(points, normals, tilted).at(0) == doctest::Approx(0.05f));
}

TEST_CASE("pipeline: identical bits with 1 and 2 threads") {
  const Engine& engine = reduced_engine();
  const ObjectInput object = default_object();
  const int threads = omp_get_max_threads();
  omp_set_num_threads(1);
  const Generation a = engine.generate(object, few_steps());
  omp_set_num_threads(2);
  const Generation b = engine.generate(object, few_steps());
  omp_set_num_threads(threads);
  CHECK(same_bits(a.motion.joints, b.motion.joints));
  CHECK(same_bits(a.motion.body_pose, b.motion.body_pose));
  CHECK(same_bits(a.motion.transl, b.motion.transl));
  CHECK(same_bits(a.motion.contact_points, b.motion.contact_points));
  // and a different seed gives a different motion
  const Generation c = engine.generate(object, few_steps(2));
  CHECK_FALSE(same_bits(a.motion.joints, c.motion.joints));
}

TEST_CASE("pipeline: contact guidance brings the wrists closer to their contact points (off > 50 > 200)") {
  const Engine& engine = reduced_engine();
  const ObjectInput object = box_with_contacts();
  double d[3];
  const float weights[3] = {0.f, 50.f, 200.f};
  for (int i = 0; i < 3; ++i) {
    GenerateOptions o = few_steps();
    o.contact_guidance = weights[i];
    d[i] = mean_wrist_distance(engine.generate(object, o).motion);
  }
  MESSAGE("mean wrist-to-contact distance (m): guidance 0: " << d[0] << ", 50: " << d[1] << ", 200: " << d[2]);
  REQUIRE(d[0] > 0);
  CHECK(d[1] < d[0]);
  CHECK(d[2] < d[1]);
}

TEST_CASE("pipeline: a padded trajectory's frames are marked invalid and carry no contacts") {
  const Engine& engine = reduced_engine();
  ObjectInput object = box_with_contacts();
  constexpr int64_t kFrames = 100;
  object.poses = object.poses.slice(0, 0, kFrames).clone();
  object.frame_valid.resize(kFrames);
  object.contact_points = object.contact_points.slice(0, 0, kFrames).clone();
  object.contact_valid = object.contact_valid.slice(0, 0, kFrames).clone();
  const Generation g = engine.generate(object, few_steps());
  CHECK(g.real_frames == kFrames);
  REQUIRE(g.motion.frames == 128);
  for (int64_t t = 0; t < 128; ++t) {
    INFO("frame " << t);
    CHECK(g.motion.valid[size_t(t)] == (t < kFrames ? 1 : 0));
    if (t >= kFrames)
      for (int k = 0; k < 4; ++k) CHECK(g.motion.contact_valid[size_t(t * 4 + k)] == 0.f);
  }
  // the padding is the release's all-zero pose
  CHECK(g.motion.object_poses[size_t(kFrames * 16 + 15)] == 0.f);
  CHECK(g.motion.object_poses[size_t((kFrames - 1) * 16 + 15)] == 1.f);
}

// cond (T, 256) and obj_tokens (T, 512) of a generation with a --dump.
struct Conditioning {
  Tensor cond, obj_tokens;
};
Conditioning conditioning_of(const Engine& engine, const ObjectInput& object, GenerateOptions o, const std::string& tag,
                             Generation* g = nullptr) {
  o.dump = test::temp_dir("pipeline_" + tag) + "/dump.npz";
  Generation r = engine.generate(object, o);
  if (g) *g = std::move(r);
  const wf::NpzReader dump(o.dump);
  return {dump.read("cond").to_tensor(), dump.read("obj_tokens").to_tensor()};
}

bool same_rows(const Tensor& a, const Tensor& b, int64_t t0, int64_t t1) {
  const int64_t w = a.dim(1);
  return std::memcmp(a.data() + t0 * w, b.data() + t0 * w, sizeof(float) * size_t((t1 - t0) * w)) == 0;
}

TEST_CASE(
    "pipeline: the networks read the trajectory's matrices as given (the release), the outputs the repaired ones") {
  const Engine& engine = reduced_engine();
  const ObjectInput box = default_object();
  Tensor raw = box.poses.clone();
  raw.at(40, 0, 0) += 0.01f;  // frame 40 off orthonormal by about 0.02: the loader repairs it, with a warning
  const std::vector<double> values(raw.data(), raw.data() + raw.numel());
  const geometry::Trajectory loaded = geometry::validate_trajectory(values.data(), raw.dim(0), "perturbed");
  REQUIRE(loaded.warnings.size() == 1);
  ObjectInput as_loaded = box, unrepaired = box, repaired = box;
  as_loaded.poses = loaded.poses;  // what load_object fills in
  as_loaded.given_poses = loaded.given_poses;
  unrepaired.poses = raw;         // every stage reads the raw matrices
  repaired.poses = loaded.poses;  // every stage reads the repaired ones
  Generation g;
  const Conditioning a = conditioning_of(engine, as_loaded, few_steps(), "given_a", &g);
  const Conditioning u = conditioning_of(engine, unrepaired, few_steps(), "given_u");
  const Conditioning r = conditioning_of(engine, repaired, few_steps(), "given_r");
  // Conditioning and object tokens (and the contact regressor before them) see the raw matrices ...
  CHECK(same_rows(a.cond, u.cond, 0, 128));
  CHECK(same_rows(a.obj_tokens, u.obj_tokens, 0, 128));
  // ... which differ from the repaired ones (at frame 40, and through the contact regressor's attention elsewhere).
  CHECK_FALSE(same_rows(a.cond, r.cond, 40, 41));
  CHECK_FALSE(same_rows(a.obj_tokens, r.obj_tokens, 40, 41));
  // The outputs carry the repaired poses.
  CHECK(g.motion.object_poses[size_t(40 * 16)] == loaded.poses.at(40, 0, 0));
  CHECK(g.motion.object_poses[size_t(40 * 16)] != raw.at(40, 0, 0));
}

TEST_CASE("pipeline: padded frames are conditioned and guided like real ones (the release) unless masked") {
  const Engine& engine = reduced_engine();
  ObjectInput object = default_object();  // contacts from the contact regressor (sigmoid validity everywhere)
  constexpr int64_t kFrames = 100;
  object.poses = object.poses.slice(0, 0, kFrames).clone();
  object.frame_valid.resize(kFrames);
  GenerateOptions masked = few_steps();
  masked.mask_padded_frames = true;
  Generation g_release, g_masked;
  const Conditioning release = conditioning_of(engine, object, few_steps(), "pad_release", &g_release);
  const Conditioning mask = conditioning_of(engine, object, masked, "pad_masked", &g_masked);
  // The real frames' conditioning is the same; on the padding the regressor's validity reaches it by default only.
  CHECK(same_rows(release.cond, mask.cond, 0, kFrames));
  CHECK_FALSE(same_rows(release.cond, mask.cond, kFrames, 128));
  CHECK_FALSE(same_rows(release.obj_tokens, mask.obj_tokens, kFrames, 128));
  // Through attention (and the guidance) the real frames' motion differs too.
  CHECK_FALSE(same_bits(g_release.motion.transl, g_masked.motion.transl));
  const auto said = [](const Generation& g, const std::string& part) {
    return std::any_of(g.log.begin(), g.log.end(),
                       [&](const std::string& l) { return l.find(part) != std::string::npos; });
  };
  CHECK(said(g_release, "conditioned and guided like real frames, as the release"));
  CHECK(said(g_masked, "padded frames masked out"));
  // Either way the outputs mark the padding invalid and give it no contacts.
  for (const Generation* g : {&g_release, &g_masked})
    for (int64_t t = kFrames; t < 128; ++t) {
      CHECK(g->motion.valid[size_t(t)] == 0);
      for (int k = 0; k < 4; ++k) CHECK(g->motion.contact_valid[size_t(t * 4 + k)] == 0.f);
    }
}

TEST_CASE("pipeline: the motion weights' smpl.model.* state (hand PCA, jaw, expression) becomes the body's defaults") {
  const std::string dir = test::temp_dir("pipeline_smplx_state");
  const int64_t V = body::default_body_model().num_vertices;
  // The reduced test weights plus the entries a converted release checkpoint carries; `fits`: expr_dirs for
  // this body's vertices, or for another body's.
  const auto weights_with_state = [&](const std::string& name, bool fits, float template_shift = 0.f) {
    wf::Manifest manifest;
    wf::NamedArrays tensors = models::release_test_tensors("velocity", "reduced", 3, manifest);
    const auto add = [&](const std::string& key, std::vector<int64_t> shape, uint64_t seed, double scale) {
      int64_t n = 1;
      for (int64_t d : shape) n *= d;
      const std::vector<double> r = test::random_doubles(size_t(n), seed, -scale, scale);
      const std::vector<float> f(r.begin(), r.end());
      tensors.emplace_back("smpl.model." + key, wf::NpyArray::from_float32(f.data(), std::move(shape)));
    };
    add("left_hand_pose", {1, 6}, 31, 1.0);
    add("right_hand_pose", {1, 6}, 32, 1.0);
    add("left_hand_components", {6, 45}, 33, 0.3);
    add("right_hand_components", {6, 45}, 34, 0.3);
    add("jaw_pose", {1, 3}, 35, 0.3);
    add("expression", {1, 10}, 36, 1.0);
    add("expr_dirs", {fits ? V : V + 1, 3, 10}, 37, 0.002);
    // The body the checkpoint was trained with: this one (moved by template_shift), or another one.
    std::vector<float> vt = body::default_body_model().v_template;
    for (float& x : vt) x += template_shift;
    if (!fits) vt.resize(vt.size() + 3, 0.f);
    tensors.emplace_back("smpl.model.v_template", wf::NpyArray::from_float32(vt.data(), {fits ? V : V + 1, 3}));
    const std::string path = dir + "/" + name + ".npz";
    wf::write_weights(path, manifest, tensors, true);
    return path;
  };
  EngineOptions o;
  o.contact_weights = dir + "/contact.npz";
  models::write_release_test_weights(o.contact_weights, "contact", "reduced", 3);
  o.motion_weights = dir + "/plain.npz";
  models::write_release_test_weights(o.motion_weights, "velocity", "reduced", 3);
  const Engine plain = Engine::load(o);
  o.motion_weights = weights_with_state("state", true);
  const Engine with_state = Engine::load(o);
  o.motion_weights = weights_with_state("other_body", false);
  const Engine other_body = Engine::load(o);
  o.motion_weights = weights_with_state("moved_body", true, 1e-3f);
  const Engine moved_body = Engine::load(o);
  const auto described = [](const Engine& e, const std::string& part) {
    return std::any_of(e.description().begin(), e.description().end(),
                       [&](const std::string& l) { return l.find(part) != std::string::npos; });
  };
  CHECK_FALSE(described(plain, "smpl.model"));
  CHECK(described(with_state, "left_hand_pose (6 PCA coefficients), right_hand_pose (6 PCA coefficients)"));
  CHECK(described(with_state, "expression (10)"));
  CHECK(described(other_body, "expression not applied"));
  // The body in use against the one the checkpoint carries (smpl.model.v_template).
  CHECK_FALSE(described(with_state, "warning"));
  CHECK(described(other_body, "trained with an SMPL-X body of " + std::to_string(V + 1) + " vertices"));
  CHECK(described(moved_body, "differs from the SMPL-X body the motion weights carry"));
  const ObjectInput object = box_with_contacts();
  const Generation a = plain.generate(object, few_steps());
  const Generation b = with_state.generate(object, few_steps());
  const Generation c = other_body.generate(object, few_steps());
  // joints (S, P, T, 55, 3): the hands (joints 25..54) and the face (22..24) take the state.
  const auto joint_moved = [&](const Generation& x, const Generation& y, int joint) {
    double m = 0;
    for (int64_t pt = 0; pt < 2 * 128; ++pt)
      for (int k = 0; k < 3; ++k) {
        const size_t i = size_t((pt * 55 + joint) * 3 + k);
        m = std::max(m, double(std::fabs(x.motion.joints[i] - y.motion.joints[i])));
      }
    return m;
  };
  // motion.npz records the defaults, so that the file re-poses to its own joints elsewhere.
  CHECK(a.motion.meta_json.find("body_state") == std::string::npos);
  CHECK(b.motion.meta_json.find("\"joints_22_54_axis_angle\"") != std::string::npos);
  CHECK(joint_moved(a, b, 30) > 1e-3);  // a left-hand finger joint
  CHECK(joint_moved(a, b, 22) > 0.0);   // the jaw moves with the expression (the template changed)
  CHECK(joint_moved(a, c, 30) > 1e-3);  // the hands still apply without the expression
}

TEST_CASE("pipeline: sample 0 of a batch equals the same seed run alone") {
  const Engine& engine = reduced_engine();
  const ObjectInput object = default_object();
  GenerateOptions alone_options = few_steps(5);
  alone_options.steps = 3;
  GenerateOptions two = alone_options;
  two.samples = 2;
  const Generation batch = engine.generate(object, two);
  const Generation alone = engine.generate(object, alone_options);
  REQUIRE(batch.motion.samples == 2);
  const size_t per = alone.motion.transl.size();
  const std::vector<float> first(batch.motion.transl.begin(), batch.motion.transl.begin() + long(per));
  const test::DiffReport r = test::compare(first.data(), alone.motion.transl.data(), int64_t(per));
  INFO(r.str());
  CHECK(r.relative() <= 1e-5);
  const std::vector<float> second(batch.motion.transl.begin() + long(per), batch.motion.transl.end());
  CHECK(test::compare(second.data(), alone.motion.transl.data(), int64_t(per)).relative() > 1e-3);
}

TEST_CASE("pipeline: the three outputs are written, read back and scene.glb validates with zero errors") {
  const Engine& engine = reduced_engine();
  const ObjectInput object = default_object();
  const Generation g = engine.generate(object, few_steps());
  const std::string dir = test::temp_dir("pipeline_outputs") + "/out";
  engine.write_outputs(g, object, dir);
  CHECK(folder_entries(dir) == std::vector<std::string>{"motion.npz", "preview.png", "scene.glb"});
  const output::MotionFile back = output::read_motion_npz(dir + "/motion.npz");
  CHECK(back.samples == 1);
  CHECK(back.frames == 128);
  CHECK(same_bits(back.joints, g.motion.joints));
  const nlohmann::json meta = nlohmann::json::parse(back.meta_json);
  CHECK(meta["seed"] == 1);
  CHECK(meta["steps"] == kSteps);
  CHECK(meta["trained_weights"] == false);
  CHECK(meta["weights_provenance"]["trained"] == false);  // the manifest's provenance, as an object
  CHECK(meta["weights_provenance"]["seed"] == 3);
  const auto run = test::run_gltf_validator(dir + "/scene.glb");
  if (run.ran) {
    test::print_validator_issues("generated scene.glb", run.report);
    CHECK(run.report["issues"]["numErrors"].get<int>() == 0);
  }
}

TEST_CASE("pipeline: an output that cannot be written leaves nothing behind") {
  const Engine& engine = reduced_engine();
  const ObjectInput object = default_object();
  const Generation g = engine.generate(object, few_steps());
  const std::string dir = test::temp_dir("pipeline_unwritable");
  // scene.glb is a folder: its rename fails after motion.npz was placed; motion.npz must be removed again.
  fs::create_directories(dir + "/scene.glb/occupied");
  CHECK_THROWS_AS(engine.write_outputs(g, object, dir), OutputError);
  CHECK(folder_entries(dir) == std::vector<std::string>{"scene.glb"});
  // a folder path under a regular file cannot be created
  std::ofstream(dir + "/file") << "x";
  CHECK_THROWS_AS(engine.write_outputs(g, object, dir + "/file/out"), OutputError);
}

TEST_CASE("pipeline: the release demo's real inputs (stacom_test01) with its ground-truth contacts") {
  const auto mesh = test::shared_data("stacom_test01/box001.obj");
  const auto traj = test::shared_data("stacom_test01/trajectory.npy");
  const auto aff = test::shared_data("stacom_test01/affordance.npz");
  const auto contacts = test::shared_data("stacom_test01/gt_contact.npz");
  if (!mesh || !traj || !aff || !contacts) return;
  const Engine& engine = reduced_engine();
  ObjectFiles files;
  files.mesh = *mesh;
  files.trajectory = *traj;
  files.affordance = *aff;
  files.contacts = *contacts;
  const ObjectInput object = load_object(files);
  CHECK(object.poses.dim(0) == 156);
  CHECK(object.affordance.dim(0) == 1024);
  GenerateOptions on = few_steps(), off = few_steps();
  off.contact_guidance = 0.f;
  const Generation g_on = engine.generate(object, on), g_off = engine.generate(object, off);
  CHECK(g_on.real_frames == 156);  // the whole trajectory, in two windows
  CHECK(g_on.motion.frames == 156);
  const double d_on = mean_wrist_distance(g_on.motion), d_off = mean_wrist_distance(g_off.motion);
  MESSAGE("stacom_test01 mean wrist-to-contact distance (m): guidance 200: " << d_on << ", off: " << d_off);
  CHECK(d_on < d_off);
  const std::string dir = test::temp_dir("pipeline_real") + "/out";
  engine.write_outputs(g_on, object, dir);
  const auto run = test::run_gltf_validator(dir + "/scene.glb");
  if (run.ran) CHECK(run.report["issues"]["numErrors"].get<int>() == 0);
}

TEST_CASE("pipeline: a body model file (the stand-in written as SMPL-X .npz + Halpe .npy) = the embedded body") {
  const std::string dir = test::temp_dir("pipeline_body");
  body::write_synthetic_body(dir + "/body.npz", dir + "/J_regressor_halpe_smplx.npy");
  EngineOptions o;
  const std::string weights = test::temp_dir("pipeline_body_weights");
  models::write_release_test_weights(weights + "/velocity.npz", "velocity", "reduced", 3);
  models::write_release_test_weights(weights + "/contact.npz", "contact", "reduced", 3);
  o.motion_weights = weights + "/velocity.npz";
  o.contact_weights = weights + "/contact.npz";
  o.body_model = dir + "/body.npz";  // the regressor is found beside it
  const Engine from_file = Engine::load(o);
  const ObjectInput object = box_with_contacts();
  const Generation a = from_file.generate(object, few_steps());
  const Generation b = reduced_engine().generate(object, few_steps());
  CHECK(same_bits(a.motion.joints, b.motion.joints));
  // without a regressor beside it, the body model is refused with the missing file named
  fs::remove(dir + "/J_regressor_halpe_smplx.npy");
  CHECK_THROWS_WITH_AS(Engine::load(o), doctest::Contains("J_regressor_halpe_smplx.npy"), wf::FormatError);
}
