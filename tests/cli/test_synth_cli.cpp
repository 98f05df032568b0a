// tests/cli/test_synth_cli.cpp — `stacom synth` end to end: the files of a data set (motion.npz layout read back,
// gt_contact layout, affordance, objects, index.json), the same bits with 1 and 2 threads, shards that split a job
// without overlap, and bad input refused with one line, exit 3, nothing written.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <set>

#include <nlohmann/json.hpp>

#include "engine/output/motion_npz.h"
#include "tests/cli_support.h"
#include "tests/test_support.h"
#include "weights_format/npy.h"

using namespace stacom;
namespace fs = std::filesystem;

namespace {

std::string bytes_of(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(f), {}};
}

nlohmann::json index_of(const fs::path& p) { return nlohmann::json::parse(bytes_of(p)); }

}  // namespace

TEST_CASE("stacom synth: a data set's files, the same bits at 1 and 2 threads") {
  const std::string dir = test::temp_dir("synth_cli");
  const test::CliRun one = test::run_stacom("synth --quiet --count 8 --seed 4 --threads 1 --out " + dir + "/a", dir);
  const test::CliRun two = test::run_stacom("synth --quiet --count 8 --seed 4 --threads 2 --out " + dir + "/b", dir);
  REQUIRE(one.exit_code == 0);
  REQUIRE(two.exit_code == 0);
  const nlohmann::json index = index_of(fs::path(dir) / "a" / "index.json");
  REQUIRE(index["sequences"].size() == 8);
  int written = 0;
  for (const nlohmann::json& e : index["sequences"]) {
    if (!e["written"].get<bool>()) {
      CHECK_FALSE(e["rejected"].get<std::string>().empty());
      continue;
    }
    ++written;
    for (const auto& f : e["files"]) {
      const fs::path a = fs::path(dir) / "a" / f.get<std::string>(), b = fs::path(dir) / "b" / f.get<std::string>();
      REQUIRE(fs::exists(a));
      CHECK(bytes_of(a) == bytes_of(b));
    }
    const std::string id = e["id"].get<std::string>();
    const output::MotionFile m = output::read_motion_npz((fs::path(dir) / "a" / (id + ".npz")).string());
    CHECK(m.samples == 1);
    CHECK(m.frames == 128);
    const wf::NpzReader contacts((fs::path(dir) / "a" / (id + "_contact.npz")).string());
    CHECK(contacts.read("points").shape == std::vector<int64_t>{128, 2, 2, 3});
    const wf::NpzReader affordance((fs::path(dir) / "a" / (id + "_affordance.npz")).string());
    CHECK(affordance.read("sampled_scores").shape == std::vector<int64_t>{1024});
    CHECK(e["quality"]["hand_drift_max_m"].get<double>() <= 0.02);
  }
  CHECK(written >= 2);
  CHECK(bytes_of(fs::path(dir) / "a" / "index.json") == bytes_of(fs::path(dir) / "b" / "index.json"));
}

TEST_CASE("stacom synth: shards split a job into disjoint candidates that cover it") {
  const std::string dir = test::temp_dir("synth_shards");
  std::set<int64_t> seen;
  for (int i = 0; i < 3; ++i) {
    REQUIRE(test::run_stacom("synth --quiet --count 7 --seed 2 --shard " + std::to_string(i) + "/3 --out " + dir, dir)
                .exit_code == 0);
    const nlohmann::json index = index_of(fs::path(dir) / ("index_shard" + std::to_string(i) + ".json"));
    for (const nlohmann::json& e : index["sequences"]) {
      const int64_t c = e["candidate"].get<int64_t>();
      CHECK(c % 3 == i);
      CHECK(seen.insert(c).second);
    }
  }
  CHECK(seen.size() == 7);
}

TEST_CASE("stacom synth: bad input is one line, exit 3, nothing written") {
  const std::string dir = test::temp_dir("synth_bad");
  for (const char* args : {"--count 0", "--shard 3/3", "--shard x", "--frames 100"}) {
    const test::CliRun r = test::run_stacom(std::string("synth ") + args + " --out " + dir + "/out", dir);
    CHECK(r.exit_code == 3);
    CHECK(r.err.find('\n') == r.err.size() - 1);
    CHECK_FALSE(fs::exists(fs::path(dir) / "out"));
  }
}

namespace {

// A lift-and-carry trajectory (T, 4, 4): at rest, lifted 0.5 m over frames 20-40, carried 1.2 m along x, set down
// over frames 90-110, at rest; `speed_scale` multiplies the carry's length.
std::vector<float> carry_trajectory(int64_t T, double speed_scale = 1.0) {
  std::vector<float> poses(size_t(T * 16), 0.f);
  for (int64_t t = 0; t < T; ++t) {
    const double up = std::clamp((double(t) - 20) / 20, 0.0, 1.0) * std::clamp((110 - double(t)) / 20, 0.0, 1.0);
    const double along = std::clamp((double(t) - 40) / 50, 0.0, 1.0) * 1.2 * speed_scale;
    float* m = &poses[size_t(t * 16)];
    m[0] = m[5] = m[10] = m[15] = 1.f;
    m[3] = float(along);
    m[7] = float(0.2 + 0.5 * up);
  }
  return poses;
}

void write_box_obj(const fs::path& path, double x, double y, double z) {
  std::ofstream f(path);
  for (int i = 0; i < 8; ++i)
    f << "v " << ((i & 1) ? x / 2 : -x / 2) << ' ' << ((i & 2) ? y / 2 : -y / 2) << ' ' << ((i & 4) ? z / 2 : -z / 2)
      << '\n';
  // Outward-facing quads as triangles (1-based): -x, +x, -y, +y, -z, +z.
  f << "f 1 5 7\nf 1 7 3\nf 2 4 8\nf 2 8 6\nf 1 2 6\nf 1 6 5\nf 3 7 8\nf 3 8 4\nf 1 3 4\nf 1 4 2\nf 5 6 8\nf 5 8 7\n";
}

}  // namespace

TEST_CASE("stacom synth: the procedural baseline on the release's demo case, ranked by stacom eval") {
  const auto data = test::shared_data("stacom_test01");
  if (!data) return;
  const std::string dir = test::temp_dir("synth_demo");
  const std::string d = *data;
  const test::CliRun r =
      test::run_stacom("synth --quiet --obj-mesh " + d + "/box001.obj --obj-traj " + d +
                           "/trajectory.npy --contacts-file " + d + "/gt_contact.npz --output-dir " + dir + "/out",
                       dir);
  REQUIRE_MESSAGE(r.exit_code == 0, r.err);
  for (const char* f : {"motion.npz", "scene.glb", "preview.png"}) CHECK(fs::exists(fs::path(dir) / "out" / f));
  const test::CliRun e = test::run_stacom("eval --json --generated " + dir + "/out/motion.npz --ground-truth " + d +
                                              "/gt_contact.npz --object " + d + "/box001.obj",
                                          dir);
  REQUIRE_MESSAGE(e.exit_code == 0, e.err);
  const nlohmann::json m = nlohmann::json::parse(e.out)["metrics"];
  CHECK(m["contact_recall"].get<double>() >= 0.99);  // every ground-truth contact frame is held
  CHECK(m["contact_f1"].get<double>() >= 0.9);
  CHECK(m["hand_drift"].get<double>() <= 0.02);
  CHECK(m["foot_sliding"].get<double>() <= 0.05);

  // The physical check of the same motion: people tracking it under PD, the object free.
  const test::CliRun p = test::run_stacom(
      "eval --json --physics --generated " + dir + "/out/motion.npz --object " + d + "/box001.obj", dir);
  REQUIRE_MESSAGE(p.exit_code == 0, p.err);
  const nlohmann::json pm = nlohmann::json::parse(p.out)["metrics"];
  for (const char* key : {"physics_object_held", "physics_position_error", "physics_rotation_error",
                          "physics_penetration", "physics_force_balance"}) {
    INFO(key);
    REQUIRE(pm[key].is_number());
    CHECK(std::isfinite(pm[key].get<double>()));
  }
  CHECK(pm["physics_object_held"].get<double>() >= 0.0);
  CHECK(pm["physics_object_held"].get<double>() <= 1.0);
  // Before the people lift it (frames 1-47 at rest) the object stays where the motion has it: held.
  CHECK(pm["physics_object_held"].get<double>() > 0.2);
  const test::CliRun no_object = test::run_stacom("eval --physics --generated " + dir + "/out/motion.npz", dir);
  CHECK(no_object.exit_code == 3);
  CHECK(no_object.err.find("--object") != std::string::npos);
}

TEST_CASE("stacom synth: a baseline that cannot be carried is one line, exit 3, nothing written") {
  const std::string dir = test::temp_dir("synth_baseline_bad");
  const fs::path box = fs::path(dir) / "box.obj", plate = fs::path(dir) / "plate.obj";
  write_box_obj(box, 0.6, 0.45, 0.4);
  write_box_obj(plate, 0.9, 0.004, 0.7);
  const int64_t T = 128;
  const std::vector<float> good = carry_trajectory(T), fast = carry_trajectory(T, 12.0);
  std::vector<float> nan = good;
  nan[size_t(50 * 16 + 7)] = std::numeric_limits<float>::quiet_NaN();
  wf::write_npy((fs::path(dir) / "good.npy").string(), wf::NpyArray::from_float32(good.data(), {T, 4, 4}));
  wf::write_npy((fs::path(dir) / "fast.npy").string(), wf::NpyArray::from_float32(fast.data(), {T, 4, 4}));
  wf::write_npy((fs::path(dir) / "nan.npy").string(), wf::NpyArray::from_float32(nan.data(), {T, 4, 4}));

  // The good case is written, so that the refusals below are about their inputs.
  const std::string ok =
      "synth --quiet --obj-mesh " + box.string() + " --obj-traj " + dir + "/good.npy --output-dir " + dir + "/ok";
  const test::CliRun r = test::run_stacom(ok, dir);
  REQUIRE_MESSAGE(r.exit_code == 0, r.err);
  CHECK(fs::exists(fs::path(dir) / "ok" / "motion.npz"));

  const std::pair<std::string, std::string> bad[] = {
      {"--obj-mesh " + plate.string() + " --obj-traj " + dir + "/good.npy", "no graspable side"},
      {"--obj-mesh " + box.string() + " --obj-traj " + dir + "/fast.npy", "m/s"},
      {"--obj-mesh " + box.string() + " --obj-traj " + dir + "/nan.npy", "finite"},
      {"--obj-mesh " + box.string(), "--obj-traj"},
      {"--obj-mesh " + box.string() + " --obj-traj " + dir + "/good.npy --count 5", "--output-dir"},
  };
  for (const auto& [args, words] : bad) {
    const std::string out = dir + "/out";
    const test::CliRun b = test::run_stacom("synth --quiet " + args + " --output-dir " + out, dir);
    CHECK_MESSAGE(b.exit_code == 3, args);
    CHECK_MESSAGE(b.err.find(words) != std::string::npos, b.err);
    CHECK(b.err.find('\n') == b.err.size() - 1);
    CHECK_MESSAGE((!fs::exists(out) || fs::is_empty(out)), args);
  }
}

TEST_CASE("stacom synth: a data set of given meshes instead of the catalogue") {
  const std::string dir = test::temp_dir("synth_meshes");
  write_box_obj(fs::path(dir) / "chest.obj", 60, 45, 40);  // centimetres
  write_box_obj(fs::path(dir) / "bench.obj", 110, 45, 35);
  const std::string args = "synth --quiet --count 6 --seed 2 --obj-scale 0.01 --mesh-objects " + dir + "/chest.obj," +
                           dir + "/bench.obj --out ";
  REQUIRE(test::run_stacom(args + dir + "/a --threads 2", dir).exit_code == 0);
  REQUIRE(test::run_stacom(args + dir + "/b --threads 1", dir).exit_code == 0);
  CHECK(bytes_of(fs::path(dir) / "a" / "index.json") == bytes_of(fs::path(dir) / "b" / "index.json"));
  const nlohmann::json index = index_of(fs::path(dir) / "a" / "index.json");
  REQUIRE(index["sequences"].size() == 6);
  int written = 0;
  for (const nlohmann::json& e : index["sequences"]) {
    const int64_t c = e["candidate"].get<int64_t>();
    CHECK(e["object"].get<std::string>() == (c % 2 == 0 ? "chest" : "bench"));
    CHECK(e["object_kind"].get<std::string>() == "mesh");
    const auto extent = e["object_extent_m"];
    CHECK(extent[0].get<double>() == doctest::Approx(c % 2 == 0 ? 0.6 : 1.1));
    written += e["written"].get<bool>() ? 1 : 0;
  }
  CHECK(written >= 3);
  CHECK(fs::exists(fs::path(dir) / "a" / "objects" / "chest.obj"));
  // --mesh-objects and the baseline's flags do not mix.
  const test::CliRun r = test::run_stacom(args + dir + "/c --obj-traj " + dir + "/none.npy", dir);
  CHECK(r.exit_code == 3);
}
