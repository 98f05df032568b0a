// tests/weights_format/test_cli_inspect.cpp — `stacom make-test-weights` and `stacom inspect` as a
// user runs them: exit 0 and the expected listing on good files, exit 3 with one line on stderr for
// corrupt ones. Skips (with a message) when the stacom binary has not been built.
#include <doctest/doctest.h>

#include <algorithm>
#include <fstream>

#include "tests/cli_support.h"
#include "tests/test_support.h"
#include "weights_format/file_io.h"
#include "weights_format/manifest.h"
#include "weights_format/test_weights.h"

using namespace stacom;
using test::run_stacom;
using Run = test::CliRun;

TEST_CASE("stacom make-test-weights writes a valid model that stacom inspect lists") {
  if (!test::have_stacom_binary()) return;
  const std::string dir = test::temp_dir("cli_inspect");
  for (const std::string& out : {dir + "/model", dir + "/model.npz"}) {
    CAPTURE(out);
    const Run made = run_stacom("make-test-weights --out " + out + " --seed 5", dir);
    REQUIRE(made.exit_code == 0);
    CHECK(made.out.find("not a trained model") != std::string::npos);
    // The model's tensors are the generator's values for seed 5.
    const wf::WeightsFile w = wf::WeightsFile::open(out);
    CHECK(w.manifest().architecture == "test-mlp");
    CHECK(w.read("layers.0.weight").bytes == wf::test_weight_array(5, "layers.0.weight", {32, 16}).bytes);
    const Run shown = run_stacom("inspect " + out, dir);
    CHECK(shown.exit_code == 0);
    CHECK(shown.out.find("architecture:  test-mlp") != std::string::npos);
    CHECK(shown.out.find("layers.0.weight") != std::string::npos);
    CHECK(shown.out.find("(32, 16)") != std::string::npos);
    CHECK(shown.out.find("valid: 8 tensors") != std::string::npos);
  }
}

TEST_CASE("stacom inspect exits 3 with a one-line message on bad input") {
  if (!test::have_stacom_binary()) return;
  const std::string dir = test::temp_dir("cli_inspect_bad");
  REQUIRE(run_stacom("make-test-weights --out " + dir + "/m", dir).exit_code == 0);
  // A tensor file cut short.
  const std::string victim = dir + "/m/layers.1.weight.npy";
  const std::vector<uint8_t> bytes = wf::read_file(victim, 1 << 20);
  wf::write_file_atomic(victim, bytes.data(), bytes.size() - 9);
  Run r = run_stacom("inspect " + dir + "/m", dir);
  CHECK(r.exit_code == 3);
  CHECK(r.err.find("layers.1.weight.npy: data:") != std::string::npos);
  CHECK(std::count(r.err.begin(), r.err.end(), '\n') == 1);
  // A file that is not a weights file, and a missing one.
  std::ofstream(dir + "/junk.npz") << "not a zip";
  r = run_stacom("inspect " + dir + "/junk.npz", dir);
  CHECK(r.exit_code == 3);
  CHECK(r.err.find("zip end record") != std::string::npos);
  CHECK(run_stacom("inspect " + dir + "/absent.npy", dir).exit_code == 3);
}
