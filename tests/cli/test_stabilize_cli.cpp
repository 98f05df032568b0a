// tests/cli/test_stabilize_cli.cpp — `stacom stabilize` end to end on the procedural baseline of the release's demo
// case: a refined motion.npz with the stage's record in its meta, the same bits for the same seed on 1 and 2
// threads, `stacom eval --physics` on the result; bad input refused with one line, exit 3, nothing written.
#include <doctest/doctest.h>

#include <cmath>
#include <filesystem>
#include <string>

#include <nlohmann/json.hpp>

#include "engine/output/motion_npz.h"
#include "tests/cli_support.h"
#include "tests/test_support.h"

using namespace stacom;
namespace fs = std::filesystem;

TEST_CASE("stacom stabilize: the demo baseline refined, recorded, repeatable, checked by eval --physics") {
  const auto data = test::shared_data("stacom_test01");
  if (!data) return;
  const std::string dir = test::temp_dir("stabilize_cli");
  const std::string d = *data;
  const test::CliRun base =
      test::run_stacom("synth --quiet --obj-mesh " + d + "/box001.obj --obj-traj " + d +
                           "/trajectory.npy --contacts-file " + d + "/gt_contact.npz --output-dir " + dir + "/base",
                       dir);
  REQUIRE_MESSAGE(base.exit_code == 0, base.err);
  const std::string in = dir + "/base/motion.npz", mesh = d + "/box001.obj";

  const test::CliRun help = test::run_stacom("stabilize --help", dir);
  CHECK(help.exit_code == 0);
  for (const char* flag : {"--motion", "--object", "--output", "--physics", "--physics-generations", "--physics-weight",
                           "--physics-write-back", "--seed", "--json"})
    CHECK_MESSAGE(help.out.find(flag) != std::string::npos, flag);

  output::MotionFile out[2];
  for (int k = 0; k < 2; ++k) {
    const std::string name = dir + "/stable" + std::to_string(k) + ".npz";
    const test::CliRun r = test::run_stacom("stabilize --json --quiet --motion " + in + " --object " + mesh +
                                                " --output " + name + " --physics release --physics-generations 2" +
                                                " --physics-threads " + std::to_string(k + 1),
                                            dir);
    REQUIRE_MESSAGE(r.exit_code == 0, r.err);
    const nlohmann::json j = nlohmann::json::parse(r.out);
    CHECK(j["preset"] == "release");
    CHECK(j["refined_frames"].get<int>() > 0);
    CHECK(j["refined_frames"].get<int>() + j["kept_frames"].get<int>() == int(j["frames"].size()));
    CHECK(j["rollouts"].get<int64_t>() == int64_t(j["frames"].size()) * 2 * 12);
    for (const auto& f : j["frames"])
      if (f["refined"].get<bool>()) CHECK(f["best_cost"].get<double>() <= f["unrefined_cost"].get<double>());
    out[k] = output::read_motion_npz(name);
    const nlohmann::json meta = nlohmann::json::parse(out[k].meta_json);
    REQUIRE(meta.contains("stabilized"));
    CHECK(meta["stabilized"]["preset"] == "release");
    CHECK(meta["stabilized"]["refined_frames"] == j["refined_frames"]);
  }
  CHECK(out[0].transl == out[1].transl);
  CHECK(out[0].joints == out[1].joints);
  const output::MotionFile original = output::read_motion_npz(in);
  CHECK(out[0].transl != original.transl);
  CHECK(out[0].object_poses == original.object_poses);

  const test::CliRun e =
      test::run_stacom("eval --json --physics --generated " + dir + "/stable0.npz --object " + mesh, dir);
  REQUIRE_MESSAGE(e.exit_code == 0, e.err);
  const nlohmann::json ej = nlohmann::json::parse(e.out);
  CHECK(std::isfinite(ej["metrics"]["physics_object_held"].get<double>()));
  CHECK(ej["physics_frames"].size() == size_t(original.frames - 1));

  // Bad input: one line, exit 3, nothing written.
  for (const std::string& args :
       {"--motion " + dir + "/none.npz --object " + mesh + " --output " + dir + "/bad.npz",
        "--motion " + in + " --object " + mesh + " --output " + dir + "/bad.txt",
        "--motion " + in + " --object " + mesh + " --output " + dir + "/bad.npz --physics-weight drift",
        "--motion " + in + " --object " + mesh + " --output " + dir + "/bad.npz --physics-weight grip=1"}) {
    const test::CliRun bad = test::run_stacom("stabilize --quiet " + args, dir);
    INFO(args);
    CHECK(bad.exit_code == 3);
    CHECK(bad.err.find("error") != std::string::npos);
    CHECK_FALSE(fs::exists(dir + "/bad.npz"));
  }
}
