// tests/cli/test_synth_cli.cpp — `stacom synth` end to end: the files of a data set (motion.npz layout read back,
// gt_contact layout, affordance, objects, index.json), the same bits with 1 and 2 threads, shards that split a job
// without overlap, and bad input refused with one line, exit 3, nothing written.
#include <doctest/doctest.h>

#include <filesystem>
#include <fstream>
#include <iterator>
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
