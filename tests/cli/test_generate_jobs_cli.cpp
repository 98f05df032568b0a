// tests/cli/test_generate_jobs_cli.cpp — `stacom generate --jobs FILE.jsonl` as a user runs it: good and bad lines
// in one file (the bad ones reported by line number, the good ones written), a summary on stdout with --json,
// --shard i/n splitting the jobs between runs with no job done twice, jobs whose outputs exist skipped unless
// --overwrite, and the flags that do not go with --jobs refused.
#include <doctest/doctest.h>

#include <filesystem>
#include <fstream>

#include <nlohmann/json.hpp>

#include "engine/output/motion_npz.h"
#include "tests/cli_support.h"
#include "tests/test_support.h"

using namespace stacom;
namespace fs = std::filesystem;

namespace {

const std::string& weights() {
  static const std::string flags = [] {
    const std::string d = test::temp_dir("jobs_weights");
    for (const char* arch : {"velocity", "contact"})
      REQUIRE(test::run_stacom(std::string("make-test-weights --arch ") + arch + " --size reduced --seed 3 --out " + d +
                                   "/" + arch + ".npz",
                               d)
                  .exit_code == 0);
    return " --steps 2 --motion-weights " + d + "/velocity.npz --contact-weights " + d + "/contact.npz";
  }();
  return flags;
}

void write_text(const std::string& path, const std::string& text) { std::ofstream(path) << text; }

}  // namespace

TEST_CASE("stacom generate --jobs: bad lines are reported by number, the others are written; --json sums up") {
  if (!test::have_stacom_binary()) return;
  const std::string dir = test::temp_dir("jobs_mixed");
  write_text(dir + "/jobs.jsonl",
             "# default box, two seeds\n"
             "{\"out\": \"out/a\", \"seed\": 1}\n"
             "{\"out\": \"out/b\", \"seed\": 2, \"batch\": 2}\n"
             "{\"out\": \"out/c\", \"mesh\": \"missing.obj\", \"trajectory\": \"missing.npy\"}\n"
             "\n"
             "{\"out\": \"out/d\", \"sede\": 3}\n"
             "not json\n"
             "{\"seed\": 4}\n");
  const test::CliRun r = test::run_stacom("generate --json --jobs " + dir + "/jobs.jsonl" + weights(), dir);
  INFO(r.err);
  CHECK(r.exit_code == 3);
  const nlohmann::json s = nlohmann::json::parse(r.out);
  CHECK(s["jobs"] == 6);
  CHECK(s["done"] == 2);
  CHECK(s["skipped"] == 0);
  REQUIRE(s["failed"].size() == 4);
  CHECK(s["failed"][0]["line"] == 4);
  CHECK(s["failed"][0]["error"].get<std::string>().find("missing.obj") != std::string::npos);
  CHECK(s["failed"][1]["line"] == 6);
  CHECK(s["failed"][1]["error"].get<std::string>().find("sede") != std::string::npos);
  CHECK(s["failed"][2]["line"] == 7);
  CHECK(s["failed"][3]["line"] == 8);
  CHECK(s["failed"][3]["error"].get<std::string>().find("\"out\"") != std::string::npos);
  CHECK(r.err.find("line 4: FAILED") != std::string::npos);
  // Relative paths are relative to the job file; batch and seed per job.
  const output::MotionFile a = output::read_motion_npz(dir + "/out/a/motion.npz");
  const output::MotionFile b = output::read_motion_npz(dir + "/out/b/motion.npz");
  CHECK(a.samples == 1);
  CHECK(b.samples == 2);
  CHECK(nlohmann::json::parse(b.meta_json)["seed"] == 2);
  CHECK_FALSE(fs::exists(dir + "/out/c"));
}

TEST_CASE("stacom generate --jobs --shard i/n: the shards split the jobs; done jobs are skipped unless --overwrite") {
  if (!test::have_stacom_binary()) return;
  const std::string dir = test::temp_dir("jobs_shards");
  std::string lines;
  for (int k = 0; k < 5; ++k) lines += "{\"out\": \"out/" + std::to_string(k) + "\", \"seed\": " + std::to_string(k) + "}\n";
  write_text(dir + "/jobs.jsonl", lines);
  const auto run = [&](const std::string& extra) {
    const test::CliRun r = test::run_stacom("generate --quiet --json --jobs " + dir + "/jobs.jsonl" + extra + weights(), dir);
    INFO(r.err);
    REQUIRE(r.exit_code == 0);
    return nlohmann::json::parse(r.out);
  };
  const nlohmann::json s0 = run(" --shard 0/2");
  CHECK(s0["in_shard"] == 3);  // jobs 0, 2, 4
  CHECK(s0["done"] == 3);
  for (int k = 0; k < 5; ++k) CHECK(fs::exists(dir + "/out/" + std::to_string(k) + "/motion.npz") == (k % 2 == 0));
  const auto stamp = fs::last_write_time(dir + "/out/0/motion.npz");
  const nlohmann::json all = run("");  // the interrupted run resumed: only the other shard's jobs are left
  CHECK(all["done"] == 2);
  CHECK(all["skipped"] == 3);
  CHECK(fs::last_write_time(dir + "/out/0/motion.npz") == stamp);
  const nlohmann::json again = run(" --shard 1/2 --overwrite");
  CHECK(again["done"] == 2);
  CHECK(again["skipped"] == 0);
}

TEST_CASE("stacom generate --jobs: flags that name one generation's inputs are refused, --shard needs --jobs") {
  if (!test::have_stacom_binary()) return;
  const std::string dir = test::temp_dir("jobs_flags");
  write_text(dir + "/jobs.jsonl", "{\"out\": \"out/a\"}\n");
  for (const std::string& extra : {std::string(" --output-dir x"), std::string(" --obj-scale 2"), std::string(" --shard 2/2")}) {
    const test::CliRun r = test::run_stacom("generate --jobs " + dir + "/jobs.jsonl" + extra + weights(), dir);
    INFO(extra << ": " << r.err);
    CHECK(r.exit_code == 3);
    CHECK_FALSE(fs::exists(dir + "/out/a"));
  }
  const test::CliRun r = test::run_stacom("generate --shard 0/2" + weights(), dir);
  CHECK(r.exit_code == 3);
  CHECK(r.err.find("--shard needs --jobs") != std::string::npos);
  const test::CliRun none = test::run_stacom("generate --jobs " + dir + "/nope.jsonl" + weights(), dir);
  CHECK(none.exit_code == 3);
}
