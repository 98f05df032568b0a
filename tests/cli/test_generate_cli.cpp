// tests/cli/test_generate_cli.cpp — `stacom generate` as a user runs it (the built binary, tests/cli_support.h):
// the embedded default scene and the release demo's real inputs with small reduced-size weight files made by
// `stacom make-test-weights --arch … --size reduced`, --json on stdout, the glTF validator on scene.glb; and
// every kind of bad input (missing file, wrong extension, wrong shape, NaN in the trajectory, empty mesh,
// weights of the wrong architecture, unwritable output folder): one line on stderr, the documented exit code,
// no output left behind.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <nlohmann/json.hpp>

#include "engine/output/motion_npz.h"
#include "tests/cli_support.h"
#include "tests/output/gltf_validator.h"
#include "tests/test_support.h"
#include "weights_format/npy.h"

using namespace stacom;
namespace fs = std::filesystem;

namespace {

using test::run_stacom;
using Run = test::CliRun;

int line_count(const std::string& text) { return int(std::count(text.begin(), text.end(), '\n')); }

// Reduced-size weight files, made once per test binary by the tool itself.
const std::string& weights_dir() {
  static const std::string dir = [] {
    const std::string d = test::temp_dir("cli_weights");
    REQUIRE(run_stacom("make-test-weights --arch velocity --size reduced --seed 3 --out " + d + "/velocity.npz", d)
                .exit_code == 0);
    REQUIRE(run_stacom("make-test-weights --arch contact --size reduced --seed 3 --out " + d + "/contact.npz", d)
                .exit_code == 0);
    return d;
  }();
  return dir;
}

std::string reduced_weights() {
  return " --motion-weights " + weights_dir() + "/velocity.npz --contact-weights " + weights_dir() + "/contact.npz";
}

std::vector<std::string> entries(const std::string& dir) {
  std::vector<std::string> names;
  if (fs::exists(dir))
    for (const auto& e : fs::directory_iterator(dir)) names.push_back(e.path().filename().string());
  std::sort(names.begin(), names.end());
  return names;
}

void write_npy(const std::string& path, const std::vector<float>& values, std::vector<int64_t> shape) {
  wf::write_npy(path, wf::NpyArray::from_float32(values.data(), std::move(shape)));
}

// A bad-input run: exit `code`, exactly one line on stderr (with --quiet) that names `mention`, nothing in out/.
void check_refused(const std::string& args, int code, const std::string& mention) {
  const std::string dir = test::temp_dir("cli_bad");
  const Run r = run_stacom("generate --quiet --steps 2 --output-dir " + dir + "/out " + args, dir);
  INFO("args: " << args << "\nstderr: " << r.err);
  CHECK(r.exit_code == code);
  CHECK(line_count(r.err) == 1);
  CHECK(r.err.rfind("stacom: error: ", 0) == 0);
  CHECK(r.err.find(mention) != std::string::npos);
  CHECK(r.out.empty());
  CHECK(entries(dir + "/out").empty());
}

}  // namespace

TEST_CASE("stacom generate --help lists the flags") {
  const std::string dir = test::temp_dir("cli_help");
  const Run r = run_stacom("generate --help", dir);
  CHECK(r.exit_code == 0);
  for (const char* flag :
       {"--obj-mesh",        "--obj-scale",     "--obj-traj",   "--affordance",    "--contact-weights",
        "--motion-weights",  "--body-model",    "--output-dir", "--physics",       "--seed",
        "--steps",           "--threads",       "--contacts",   "--contacts-file", "--batch",
        "--quiet",           "--json",          "--inject",     "--dump",          "--contact-guidance",
        "--smooth-guidance", "--prior-guidance"})
    CHECK_MESSAGE(r.out.find(flag) != std::string::npos, flag);
}

TEST_CASE("stacom generate on the embedded default: three outputs, --json summary, zero glTF validator errors") {
  const std::string dir = test::temp_dir("cli_default");
  const Run r =
      run_stacom("generate --steps 3 --batch 2 --physics --physics-generations 2 --json --output-dir " + dir + "/out" + reduced_weights(), dir);
  INFO(r.err);
  REQUIRE(r.exit_code == 0);
  CHECK(entries(dir + "/out") == std::vector<std::string>{"motion.npz", "preview.png", "scene.glb"});
  const nlohmann::json summary = nlohmann::json::parse(r.out);
  CHECK(summary["status"] == "ok");
  CHECK(summary["samples"] == 2);
  CHECK(summary["steps"] == 3);
  CHECK(summary["trained_weights"] == false);
  // The log says plainly what it used.
  CHECK(r.err.find("embedded default") != std::string::npos);
  CHECK(r.err.find("random weights (seeded test weights), not a trained model") != std::string::npos);
  // --physics alone runs the default preset's stage at step K−2 and records it.
  CHECK(r.err.find("physics (paper)") != std::string::npos);
  const output::MotionFile m = output::read_motion_npz(dir + "/out/motion.npz");
  CHECK(m.samples == 2);
  CHECK(m.frames == 128);
  const nlohmann::json meta = nlohmann::json::parse(m.meta_json);
  CHECK(meta["physics"].get<std::string>().rfind("physics (paper): ", 0) == 0);
  const auto run = test::run_gltf_validator(dir + "/out/scene.glb");
  if (run.ran) {
    test::print_validator_issues("stacom generate (embedded default)", run.report);
    CHECK(run.report["issues"]["numErrors"].get<int>() == 0);
  }
}

TEST_CASE("stacom generate on the release demo's inputs (stacom_test01) with its ground-truth contacts") {
  const auto mesh = test::shared_data("stacom_test01/box001.obj");
  const auto traj = test::shared_data("stacom_test01/trajectory.npy");
  const auto aff = test::shared_data("stacom_test01/affordance.npz");
  const auto contacts = test::shared_data("stacom_test01/gt_contact.npz");
  if (!mesh || !traj || !aff || !contacts) return;
  const std::string dir = test::temp_dir("cli_real");
  const Run r = run_stacom("generate --steps 3 --quiet --json --obj-mesh " + *mesh + " --obj-traj " + *traj +
                               " --affordance " + *aff + " --contacts file --contacts-file " + *contacts +
                               " --output-dir " + dir + "/out" + reduced_weights(),
                           dir);
  INFO(r.err);
  REQUIRE(r.exit_code == 0);
  CHECK(r.err.find("stacom:") == std::string::npos);  // --quiet: none of the tool's log lines
  const nlohmann::json summary = nlohmann::json::parse(r.out);
  CHECK(summary["real_frames"] == 156);  // the whole trajectory, in two windows
  const output::MotionFile m = output::read_motion_npz(dir + "/out/motion.npz");
  // The ground truth's contacts in storage order [left, right]: frame 60, person 0, left hand.
  const wf::NpyArray gt = wf::NpzReader(*contacts).read("points");
  const std::vector<float> gt_points = gt.to_float32();
  for (int c = 0; c < 3; ++c)
    CHECK(m.contact_points[size_t((60 * 4 + 0) * 3 + c)] == gt_points[size_t((60 * 4 + 0) * 3 + c)]);
  const auto run = test::run_gltf_validator(dir + "/out/scene.glb");
  if (run.ran) CHECK(run.report["issues"]["numErrors"].get<int>() == 0);
}

TEST_CASE("stacom generate --physics on the demo's inputs: the stage at K-2 recorded, 1 and 2 stage threads the same bits") {
  const auto mesh = test::shared_data("stacom_test01/box001.obj");
  const auto traj = test::shared_data("stacom_test01/trajectory.npy");
  const auto contacts = test::shared_data("stacom_test01/gt_contact.npz");
  if (!mesh || !traj || !contacts) return;
  const std::string dir = test::temp_dir("cli_physics");
  std::vector<output::MotionFile> runs;
  for (const char* threads : {"1", "2"}) {
    const Run r = run_stacom("generate --steps 3 --json --obj-mesh " + *mesh + " --obj-traj " + *traj +
                                 " --contacts file --contacts-file " + *contacts +
                                 " --physics release --physics-generations 2 --physics-threads " + threads +
                                 " --output-dir " + dir + "/out" + threads + reduced_weights(),
                             dir);
    INFO(r.err);
    REQUIRE(r.exit_code == 0);
    CHECK(r.err.find("physics (release): ") != std::string::npos);
    runs.push_back(output::read_motion_npz(dir + "/out" + threads + "/motion.npz"));
  }
  const nlohmann::json meta = nlohmann::json::parse(runs[0].meta_json);
  const std::string record = meta["physics"].get<std::string>();
  INFO(record);
  CHECK(record.rfind("physics (release): 23 frame(s) searched: ", 0) == 0);  // every 3rd of 69 contact frames
  // Random test weights decode to poses whose frame-to-frame velocities are tens of m/s: their rollouts blow up and
  // the frames keep their unrefined poses, each with a warning in the record (the refinement itself is measured on
  // real motion in tests/physics/test_stage.cpp).
  if (record.find(" 0 kept") == std::string::npos) {
    REQUIRE(meta["physics_warnings"].is_array());
    CHECK(meta["physics_warnings"][0].get<std::string>().find("keeps its unrefined pose") != std::string::npos);
  }
  CHECK(runs[0].transl == runs[1].transl);
  CHECK(runs[0].joints == runs[1].joints);
  CHECK(runs[0].body_pose == runs[1].body_pose);
  for (float v : runs[0].joints) REQUIRE(std::isfinite(v));

  // A bad physics option is one line and exit 3, before any work.
  const Run bad = run_stacom("generate --steps 3 --physics paper --physics-weight grip=2 --output-dir " + dir +
                                 "/bad" + reduced_weights(),
                             dir);
  CHECK(bad.exit_code == 3);
  CHECK(bad.err.find("unknown physics weight 'grip'") != std::string::npos);
  CHECK_FALSE(std::filesystem::exists(dir + "/bad/motion.npz"));
}

TEST_CASE("stacom generate: bad inputs exit with their documented code, one line, no output") {
  const std::string dir = test::temp_dir("cli_inputs");
  const std::string box = dir + "/box.obj";
  std::ofstream(box) << "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n";
  const std::string traj = dir + "/traj.npy";
  std::vector<float> poses(10 * 16, 0.f);
  for (int t = 0; t < 10; ++t)
    for (int i = 0; i < 4; ++i) poses[size_t(t * 16 + i * 5)] = 1.f;
  write_npy(traj, poses, {10, 4, 4});
  const std::string object = " --obj-mesh " + box + " --obj-traj " + traj;

  SUBCASE("missing file") { check_refused("--obj-mesh " + dir + "/absent.obj --obj-traj " + traj, 3, "absent.obj"); }
  SUBCASE("wrong extension") {
    std::ofstream(dir + "/mesh.stl") << "solid x\n";
    check_refused("--obj-mesh " + dir + "/mesh.stl --obj-traj " + traj, 3, "unsupported extension");
  }
  SUBCASE("wrong shape") {
    write_npy(dir + "/bad_shape.npy", std::vector<float>(10 * 9, 0.f), {10, 3, 3});
    check_refused("--obj-mesh " + box + " --obj-traj " + dir + "/bad_shape.npy", 3, "bad_shape.npy");
  }
  SUBCASE("NaN in the trajectory") {
    std::vector<float> nan_poses = poses;
    nan_poses[size_t(3 * 16 + 3)] = std::nanf("");
    write_npy(dir + "/nan.npy", nan_poses, {10, 4, 4});
    check_refused("--obj-mesh " + box + " --obj-traj " + dir + "/nan.npy", 3, "nan.npy");
  }
  SUBCASE("empty mesh") {
    std::ofstream(dir + "/empty.obj") << "# nothing\nv 0 0 0\n";
    check_refused("--obj-mesh " + dir + "/empty.obj --obj-traj " + traj, 3, "empty.obj");
  }
  SUBCASE("weights of the wrong architecture") {
    check_refused(object + " --motion-weights " + weights_dir() + "/contact.npz --contact-weights " + weights_dir() +
                      "/contact.npz",
                  3, "architecture");
  }
  SUBCASE("a contacts file of the wrong length") {
    const std::vector<float> points(7 * 12, 0.f), valid(7 * 4, 0.f);
    wf::write_npz(dir + "/contacts.npz", {{"points", wf::NpyArray::from_float32(points.data(), {7, 2, 2, 3})},
                                          {"valid", wf::NpyArray::from_float32(valid.data(), {7, 2, 2})}});
    check_refused(object + " --contacts file --contacts-file " + dir + "/contacts.npz", 3, "points");
  }
  SUBCASE("unwritable output folder") {
    std::ofstream(dir + "/a_file") << "x";
    const Run r = run_stacom("generate --quiet --steps 2 --output-dir " + dir + "/a_file/out" + object, dir);
    INFO(r.err);
    CHECK(r.exit_code == 4);
    CHECK(line_count(r.err) == 1);
    CHECK(r.err.find("a_file/out") != std::string::npos);
  }
  SUBCASE("bad command line") {
    const Run r = run_stacom("generate --contacts sometimes", dir);
    CHECK(r.exit_code == 2);
  }
}

// (That seed 99 alone gives another motion is checked in tests/pipeline.)
TEST_CASE("stacom generate --dump writes the intermediates and --inject x0 reproduces the run under another seed") {
  const std::string dir = test::temp_dir("cli_dump");
  const Run first = run_stacom(
      "generate --quiet --steps 3 --seed 7 --dump " + dir + "/dump.npz --output-dir " + dir + "/a" + reduced_weights(),
      dir);
  INFO(first.err);
  REQUIRE(first.exit_code == 0);
  const wf::NpzReader dump(dir + "/dump.npz");
  for (const char* key : {"contact_points", "contact_logits", "cond", "obj_tokens", "x_steps", "v_steps", "out"})
    CHECK_MESSAGE(dump.has(key), key);
  const wf::NpyArray x_steps = dump.read("x_steps");
  REQUIRE(x_steps.shape == std::vector<int64_t>{4, 1, 128, 2, 235});
  // x0 = x_steps[0], injected into a run with another seed: the same motion, bit for bit.
  const std::vector<float> all = x_steps.to_float32();
  const std::vector<float> x0(all.begin(), all.begin() + 128 * 2 * 235);
  wf::write_npz(dir + "/inject.npz", {{"x0", wf::NpyArray::from_float32(x0.data(), {1, 128, 2, 235})}});
  const Run second = run_stacom("generate --quiet --steps 3 --seed 99 --inject " + dir + "/inject.npz --output-dir " +
                                    dir + "/b" + reduced_weights(),
                                dir);
  INFO(second.err);
  REQUIRE(second.exit_code == 0);
  const output::MotionFile a = output::read_motion_npz(dir + "/a/motion.npz");
  const output::MotionFile b = output::read_motion_npz(dir + "/b/motion.npz");
  CHECK(test::compare(a.joints.data(), b.joints.data(), int64_t(a.joints.size())).max_abs_diff == 0.0);
}

TEST_CASE("stacom generate --prior-guidance needs discriminator weights and uses them when given") {
  const std::string dir = test::temp_dir("cli_prior");
  check_refused("--prior-guidance 1" + reduced_weights(), 3, "--body-disc-weights");
  REQUIRE(run_stacom("make-test-weights --arch body-disc --size reduced --out " + dir + "/body.npz", dir).exit_code ==
          0);
  REQUIRE(run_stacom("make-test-weights --arch interaction-disc --size reduced --out " + dir + "/inter.npz", dir)
              .exit_code == 0);
  const std::string discs =
      " --body-disc-weights " + dir + "/body.npz --interaction-disc-weights " + dir + "/inter.npz";
  const Run off =
      run_stacom("generate --quiet --steps 2 --output-dir " + dir + "/off" + reduced_weights() + discs, dir);
  const Run on =
      run_stacom("generate --steps 2 --prior-guidance 5 --output-dir " + dir + "/on" + reduced_weights() + discs, dir);
  INFO(on.err);
  REQUIRE(off.exit_code == 0);
  REQUIRE(on.exit_code == 0);
  CHECK(on.err.find("prior 5") != std::string::npos);
  const output::MotionFile a = output::read_motion_npz(dir + "/off/motion.npz");
  const output::MotionFile b = output::read_motion_npz(dir + "/on/motion.npz");
  CHECK(test::compare(a.body_pose.data(), b.body_pose.data(), int64_t(a.body_pose.size())).max_abs_diff > 1e-4);
}
