// tests/metrics/test_cli_eval.cpp — `stacom eval` as a user runs it: the JSON numbers equal the library's
// evaluate() on the same files, the table names every metric and every skipped one, and bad inputs give
// one line on stderr and a non-zero exit. Skips when the stacom binary has not been built.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "engine/geometry/mesh.h"
#include "engine/metrics/evaluate.h"
#include "engine/output/motion_npz.h"
#include "tests/cli_support.h"
#include "tests/metrics/metric_cases.h"
#include "tests/test_support.h"

using namespace stacom;
using test::run_stacom;

namespace {

// A box as an OBJ in centimetres (so that --obj-scale 0.01 is exercised): 40 × 40 × 40 cm, centre y = 60 cm.
void write_box_obj_cm(const std::string& path) {
  const geometry::TriMesh box = test::box_mesh({-20, 40, -20}, {20, 80, 20});
  std::ofstream f(path);
  for (const geometry::Vec3& v : box.vertices) f << "v " << v.x << ' ' << v.y << ' ' << v.z << '\n';
  for (const auto& t : box.faces) f << "f " << t[0] + 1 << ' ' << t[1] + 1 << ' ' << t[2] + 1 << '\n';
}

// Two samples standing, person 0's feet sliding at 0.6 m/s along X; sample 1 is sample 0 moved by (0.3, 0, 0.4).
output::MotionFile batch() {
  output::MotionFile m = test::standing_motion(2, 8);
  for (int64_t t = 0; t < 8; ++t)
    for (int64_t p = 0; p < 2; ++p) {
      float* a = &m.transl[size_t(((0 * 2 + p) * 8 + t) * 3)];
      float* b = &m.transl[size_t(((1 * 2 + p) * 8 + t) * 3)];
      if (p == 0) a[0] += 0.02f * float(t);
      b[0] = a[0] + 0.3f, b[2] = a[2] + 0.4f;
    }
  test::fill_joints(m);
  return m;
}

void check_same_metrics(const nlohmann::json& j, const metrics::EvalReport& r) {
  REQUIRE(j.contains("metrics"));
  CHECK(j["metrics"].size() == r.values.size());
  for (const metrics::MetricValue& v : r.values) {
    CAPTURE(v.key);
    REQUIRE(j["metrics"].contains(v.key));
    if (std::isfinite(v.value))
      CHECK(j["metrics"][v.key].get<double>() == doctest::Approx(v.value).epsilon(1e-12));
    else
      CHECK(j["metrics"][v.key].is_null());
  }
  CHECK(j["skipped"].size() == r.skipped.size());
}

}  // namespace

TEST_CASE("stacom eval --json equals evaluate() on the same files; the table lists metrics and skips") {
  if (!test::have_stacom_binary()) return;
  const std::string dir = test::temp_dir("cli_eval");
  const output::MotionFile g = batch();
  output::MotionFile truth = test::standing_motion(1, 8);
  test::fill_joints(truth);
  truth.contact_valid[3] = 1.f;  // frame 0, person 1, right hand
  output::write_motion_npz(dir + "/gen.npz", g);
  output::write_motion_npz(dir + "/truth.npz", truth);
  write_box_obj_cm(dir + "/box.obj");

  const test::CliRun r = run_stacom("eval --generated " + dir + "/gen.npz --ground-truth " + dir +
                                        "/truth.npz --object " + dir + "/box.obj --obj-scale 0.01 --json",
                                    dir);
  REQUIRE(r.exit_code == 0);
  const nlohmann::json j = nlohmann::json::parse(r.out);
  geometry::LoadOptions cm;
  cm.scale = 0.01;
  const geometry::TriMesh box = geometry::load_mesh(dir + "/box.obj", cm).mesh;
  const output::MotionFile g_read = output::read_motion_npz(dir + "/gen.npz");
  const output::MotionFile t_read = output::read_motion_npz(dir + "/truth.npz");
  metrics::EvalInputs in;
  in.generated = &g_read;
  in.truth = &t_read;
  in.object = &box;
  in.body = &body::default_body_model();
  const metrics::EvalReport lib = metrics::evaluate(in);
  check_same_metrics(j, lib);
  CHECK(j["samples"] == 2);
  CHECK(j["compared_frames"] == 8);
  CHECK(j["ground_truth_kind"] == "motion.npz: bodies and contacts");
  // Person 0 slides at 0.6 m/s, person 1 stands, with as many planted frame-feet: mean 0.3 m/s.
  CHECK(j["metrics"]["foot_sliding"].get<double>() == doctest::Approx(0.3).epsilon(1e-4));
  CHECK(j["metrics"]["diversity"].get<double>() == doctest::Approx(0.5).epsilon(1e-5));
  CHECK(j["contact_counts"]["false_negative"] == 2);  // the one ground-truth contact, missed in both samples
  bool fid_skipped = false;
  for (const auto& s : j["skipped"]) fid_skipped |= s["metric"] == "fid";
  CHECK(fid_skipped);

  // The table: without an object and ground truth, the skipped metrics say which input is missing.
  const test::CliRun table = run_stacom("eval --generated " + dir + "/gen.npz", dir);
  REQUIRE(table.exit_code == 0);
  for (const char* part : {"foot sliding", "diversity", "skipped:", "contact", "needs the object mesh (--object)",
                           "fid", "needs reference motions", "(stacom eval --fid-reference)", "synthetic stand-in body"})
    CHECK_MESSAGE(table.out.find(part) != std::string::npos, part);
  // FID options without references, and motions too short for the feature extractor: one line, exit 3.
  const test::CliRun lone = run_stacom("eval --generated " + dir + "/gen.npz --fid-generated " + dir + "/gen.npz", dir);
  CHECK(lone.exit_code == 3);
  CHECK(lone.err.find("need --fid-reference") != std::string::npos);
  const test::CliRun short_motion =
      run_stacom("eval --generated " + dir + "/gen.npz --fid-reference " + dir + "/gen.npz", dir);
  CHECK(short_motion.exit_code == 3);
  CHECK(short_motion.err.find("at least 13 valid frames") != std::string::npos);
}

TEST_CASE("stacom eval against the release's gt_contact.npz") {
  if (!test::have_stacom_binary()) return;
  const auto contacts = test::shared_data("stacom_test01/gt_contact.npz");
  const auto mesh = test::shared_data("stacom_test01/box001.obj");
  if (!contacts || !mesh) return;
  const std::string dir = test::temp_dir("cli_eval_gt");
  const metrics::ContactLabels labels = metrics::read_gt_contact_npz(*contacts);
  // Nobody near the object: every ground-truth contact is missed, every other frame-hand a true negative.
  output::MotionFile g = test::standing_motion(1, labels.frames);
  for (int64_t p = 0; p < 2; ++p)
    for (int64_t t = 0; t < labels.frames; ++t) g.transl[size_t((p * labels.frames + t) * 3)] += p ? -5.f : 5.f;
  test::fill_joints(g);
  output::write_motion_npz(dir + "/gen.npz", g);
  const test::CliRun r =
      run_stacom("eval --json --generated " + dir + "/gen.npz --ground-truth " + *contacts + " --object " + *mesh, dir);
  REQUIRE(r.exit_code == 0);
  const nlohmann::json j = nlohmann::json::parse(r.out);
  const int64_t positives = std::count(labels.valid.begin(), labels.valid.end(), uint8_t(1));
  CHECK(j["ground_truth_kind"] == "gt_contact.npz: contacts only");
  CHECK(j["contact_counts"]["false_negative"] == positives);
  CHECK(j["contact_counts"]["true_negative"] == labels.frames * 4 - positives);
  CHECK(j["metrics"]["contact_accuracy"].get<double>() ==
        doctest::Approx(1.0 - double(positives) / double(labels.frames * 4)));
  CHECK(j["metrics"]["contact_precision"].is_null());
  CHECK(j["metrics"]["penetration_deep_frames"].get<double>() == 0.0);
  bool idf_skipped = false;
  for (const auto& s : j["skipped"])
    if (s["metric"] == "idf") idf_skipped = s["reason"].get<std::string>().find("contacts only") != std::string::npos;
  CHECK(idf_skipped);
}

TEST_CASE("stacom eval: bad inputs give one line and a non-zero exit") {
  if (!test::have_stacom_binary()) return;
  const std::string dir = test::temp_dir("cli_eval_bad");
  output::MotionFile g = test::standing_motion(1, 4);
  test::fill_joints(g);
  output::write_motion_npz(dir + "/gen.npz", g);
  std::ofstream(dir + "/notes.txt") << "not a motion";
  std::ofstream(dir + "/junk.npz") << "not a zip";
  std::vector<float> contact_points(size_t(4 * 12), 0.f), contact_valid(size_t(4 * 3), 1.f);  // valid (4, 3): wrong
  wf::write_npz(dir + "/bad_contacts.npz",
                {{"points", wf::NpyArray::from_float32(contact_points.data(), {4, 2, 2, 3})},
                 {"valid", wf::NpyArray::from_float32(contact_valid.data(), {4, 3})}},
                false);
  struct Case {
    std::string args, part;
    int exit_code;
  };
  const std::string gen = " --generated " + dir + "/gen.npz";
  const std::vector<Case> cases = {
      {"--generated " + dir + "/absent.npz", "absent.npz: file: does not exist", 3},
      {"--generated " + dir + "/notes.txt", "expects an .npz file", 3},
      {"--generated " + dir + "/junk.npz", "junk.npz", 3},
      {gen + " --ground-truth " + dir + "/bad_contacts.npz", "bad_contacts.npz: valid: expected (4, 2, 2)", 3},
      {gen + " --object " + dir + "/absent.obj", "absent.obj", 3},
      {gen + " --body-model " + dir + "/absent_smplx.npz", "absent_smplx.npz", 3},
      {gen + " --obj-scale -1 --object x.obj", "--obj-scale", 2},
  };
  for (const Case& c : cases) {
    CAPTURE(c.args);
    const test::CliRun r = run_stacom("eval " + c.args, dir);
    CHECK(r.exit_code == c.exit_code);
    CHECK_MESSAGE(r.err.find(c.part) != std::string::npos, r.err);
    if (c.exit_code == 3) CHECK(std::count(r.err.begin(), r.err.end(), '\n') == 1);
    CHECK(r.out.empty());
  }
  CHECK(run_stacom("eval", dir).exit_code == 2);  // --generated is required
}
