// tests/cli/test_training_data_cli.cpp — `stacom training-data` on a small `stacom synth` data set: every array of
// docs/TRAINING.md §1 with its shape, the person vectors decoding back to the motion.npz poses with the body
// model's Halpe keypoints, contact normals unit and outward, BPS draws that differ; bad input refused with one
// line, exit 3, nothing written.
#include <doctest/doctest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>

#include <nlohmann/json.hpp>

#include "engine/body/body_model.h"
#include "engine/body/rotations.h"
#include "engine/body/synthetic_body.h"
#include "engine/features/features.h"
#include "engine/output/motion_npz.h"
#include "tests/cli_support.h"
#include "tests/test_support.h"
#include "weights_format/npy.h"

using namespace stacom;
namespace fs = std::filesystem;

TEST_CASE("stacom training-data: the arrays of a synth data set match its motion, contacts and body model") {
  if (!test::have_stacom_binary()) return;
  const std::string dir = test::temp_dir("training_data_cli");
  REQUIRE(test::run_stacom("synth --quiet --count 6 --seed 3 --frames 140 --out " + dir + "/data", dir).exit_code == 0);
  const test::CliRun r =
      test::run_stacom("training-data --quiet --bps-draws 2 --data " + dir + "/data --out " + dir + "/arrays", dir);
  INFO(r.err);
  REQUIRE(r.exit_code == 0);
  std::ifstream in(dir + "/arrays/index.json");
  const nlohmann::json index = nlohmann::json::parse(std::string(std::istreambuf_iterator<char>(in), {}));
  REQUIRE(index["sequences"].size() >= 1);
  CHECK(fs::exists(dir + "/arrays/bps_basis.npy"));

  const body::BodyModel& body = body::default_body_model();
  for (const nlohmann::json& s : index["sequences"]) {
    const std::string id = s["id"];
    INFO(id);
    const output::MotionFile motion = output::read_motion_npz(dir + "/data/" + id + ".npz");
    const wf::NpzReader z(dir + "/arrays/" + id + ".npz");
    const int64_t T = motion.frames;
    REQUIRE(T == 140);
    const Tensor x = z.read("x").to_tensor();
    CHECK(x.shape() == Shape({T, 2, 235}));
    CHECK(z.read("valid").shape == std::vector<int64_t>{T, 2});
    CHECK(z.read("obj_pose").shape == std::vector<int64_t>{T, 4, 4});
    CHECK(z.read("obj_surface").shape == std::vector<int64_t>{1024, 7});
    CHECK(z.read("obj_bps").shape == std::vector<int64_t>{2, 1024});
    CHECK(z.read("contact_points").shape == std::vector<int64_t>{T, 2, 2, 3});
    CHECK(z.read("contact_valid").shape == std::vector<int64_t>{T, 2, 2});

    for (int p = 0; p < 2; ++p) {
      Tensor xp({T, 235});
      for (int64_t t = 0; t < T; ++t)
        for (int i = 0; i < 235; ++i) xp.at(t, i) = x.data()[(t * 2 + p) * 235 + i];
      const features::PersonParams params = features::decode_person(xp);
      double rot_err = 0, transl_err = 0, identity_err = 0;
      for (int64_t t = 0; t < T; ++t) {
        float R[9];
        body::axis_angle_to_matrix(&motion.body_pose[size_t(((p * T + t) * 21 + 3) * 3)], R);  // SMPL joint 4
        for (int k = 0; k < 9; ++k) rot_err = std::max(rot_err, double(std::fabs(R[k] - params.rotations.data()[(t * 24 + 4) * 9 + k])));
        for (int k = 0; k < 3; ++k)
          transl_err = std::max(transl_err, double(std::fabs(params.transl.at(t, k) - motion.transl[size_t((p * T + t) * 3 + k)])));
        for (int j = 22; j < 24; ++j)
          for (int k = 0; k < 9; ++k)
            identity_err = std::max(identity_err, double(std::fabs(params.rotations.data()[(t * 24 + j) * 9 + k] - (k % 4 == 0 ? 1.f : 0.f))));
      }
      CHECK(rot_err < 1e-5);
      CHECK(transl_err == 0);
      CHECK(identity_err == 0);
      // Halpe keypoints: the body model's on the same poses (a frame in the middle).
      const int64_t t = T / 2;
      Tensor rotations({1, 22, 9}), betas({1, 10}), transl({1, 3});
      for (int j = 0; j < 22; ++j)
        for (int k = 0; k < 9; ++k) rotations.data()[j * 9 + k] = params.rotations.data()[(t * 24 + j) * 9 + k];
      for (int k = 0; k < 10; ++k) betas.at(0, k) = params.betas.at(t, k);
      for (int k = 0; k < 3; ++k) transl.at(0, k) = params.transl.at(t, k);
      body::BodyRequest request;
      request.keypoints = &body::default_halpe_plan();
      const body::BodyOutputs out = body::body_forward(body, rotations, betas, transl, request);
      double halpe_err = 0;
      for (int i = 0; i < 26 * 3; ++i)
        halpe_err = std::max(halpe_err, double(std::fabs(out.keypoints.data()[i] - params.halpe.data()[t * 78 + i])));
      CHECK(halpe_err < 1e-5);
    }

    // Contact normals: unit and pointing away from the object's centre where a hand holds.
    const std::vector<float> points = z.read("contact_points").to_float32(), normals = z.read("contact_normals").to_float32(),
                             valid = z.read("contact_valid").to_float32();
    int64_t held = 0;
    for (int64_t t = 0; t < T; ++t)
      for (int h = 0; h < 4; ++h) {
        if (valid[size_t(t * 4 + h)] < 0.5f) continue;
        ++held;
        const float* n = &normals[size_t((t * 4 + h) * 3)];
        const float* q = &points[size_t((t * 4 + h) * 3)];
        const float* M = &motion.object_poses[size_t(t * 16)];
        CHECK(std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]) == doctest::Approx(1.0).epsilon(1e-4));
        CHECK(n[0] * (q[0] - M[3]) + n[1] * (q[1] - M[7]) + n[2] * (q[2] - M[11]) > 0);
      }
    CHECK(held > 0);
    const std::vector<float> bps = z.read("obj_bps").to_float32();
    double diff = 0;
    for (size_t i = 0; i < 1024; ++i) diff += std::fabs(bps[i] - bps[1024 + i]);
    CHECK(diff > 0);
  }

  // Bad input: one line, exit 3, nothing written.
  const test::CliRun missing = test::run_stacom("training-data --data " + dir + " --out " + dir + "/bad", dir);
  CHECK(missing.exit_code == 3);
  CHECK(missing.err.find("index.json") != std::string::npos);
  CHECK(!fs::exists(dir + "/bad"));
}
