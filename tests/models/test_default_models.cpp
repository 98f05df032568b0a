// tests/models/test_default_models.cpp — the default models embedded from models/default: each loads with its
// loader, its provenance says it was trained (on procedural data), and Engine::load({}) runs a short generation
// with them; a 300-frame trajectory in windows, its joins measured.
#include <doctest/doctest.h>

#include <cmath>
#include <string>

#include <nlohmann/json.hpp>

#include "engine/metrics/metrics.h"
#include "engine/metrics/motion_features.h"
#include "engine/models/contact_regressor.h"
#include "engine/models/default_models.h"
#include "engine/models/discriminators.h"
#include "engine/models/velocity_transformer.h"
#include "engine/pipeline/default_scene.h"
#include "engine/stacom.h"

using namespace stacom;

TEST_CASE("default models: every one loads and its provenance says trained on procedural data") {
  for (const models::DefaultModel which : models::kAllDefaultModels) {
    const wf::WeightsFile file = models::open_default_model(which);
    INFO(file.path());
    CHECK(file.path() == models::default_model_name(which));
    const nlohmann::json& p = file.manifest().provenance;
    REQUIRE(p.contains("trained"));
    CHECK(p["trained"] == true);
    CHECK(p.value("source", "").find("procedural data") != std::string::npos);
    CHECK(p.contains("steps"));
    CHECK(p["steps"].get<int64_t>() > 0);
    CHECK(p.contains("final_losses"));
    CHECK(p.value("script", "").rfind("tools/train/", 0) == 0);
    CHECK(p["data"]["generator"] == "stacom synth");
    switch (which) {
      case models::DefaultModel::Velocity: CHECK_NOTHROW(models::VelocityTransformer::load(file)); break;
      case models::DefaultModel::Contact: CHECK_NOTHROW(models::ContactRegressor::load(file)); break;
      case models::DefaultModel::BodyDiscriminator: CHECK_NOTHROW(models::AMPDiscriminator::load(file)); break;
      case models::DefaultModel::InteractionDiscriminator:
        CHECK_NOTHROW(models::InteractionAMPDiscriminator::load(file));
        break;
      case models::DefaultModel::MotionFeatures: CHECK_NOTHROW(metrics::LearnedMotionFeatures::load(file)); break;
    }
  }
}

TEST_CASE("default models: Engine::load({}) uses them, names them and generates") {
  const Engine engine = Engine::load({});
  std::string log;
  for (const std::string& line : engine.description()) log += line + "\n";
  INFO(log);
  CHECK(log.find("embedded models/default/velocity.npz") != std::string::npos);
  CHECK(log.find("embedded models/default/contact.npz") != std::string::npos);
  CHECK(log.find("RANDOM") == std::string::npos);
  GenerateOptions options;
  options.steps = 4;
  const Generation g = engine.generate(default_object(), options);
  CHECK(g.motion.samples == 1);
  CHECK(g.motion.frames == 128);
  for (float v : g.motion.transl) REQUIRE(std::isfinite(v));
  const nlohmann::json meta = nlohmann::json::parse(g.motion.meta_json);
  CHECK(meta["trained_weights"] == true);
  CHECK(meta["weights_provenance"]["trained"] == true);
}

TEST_CASE("default models: a 300-frame carry in windows joins seamlessly (join ratios <= 1.5)") {
  const Engine engine = Engine::load({});
  ObjectInput object = default_object();
  object.poses = pipeline::lift_and_carry_trajectory({}, 300);
  object.frame_valid.assign(300, 1);
  GenerateOptions options;
  options.samples = 2;
  const Generation g = engine.generate(object, options);
  REQUIRE(g.motion.frames == 300);
  const std::vector<metrics::JoinSpan> joins = metrics::window_joins(g.motion.meta_json, 300);
  REQUIRE(joins.size() == 2);
  const std::vector<metrics::JoinMeasure> measured =
      metrics::join_ratios(g.motion.joints.data(), 2, 2, 300, output::kMotionJoints, g.motion.valid.data(), 22, joins);
  for (const metrics::JoinMeasure& m : measured) {
    MESSAGE("join over frames " << m.span.first << "-" << m.span.last << ": position ratio " << m.position_ratio
                                << ", velocity ratio " << m.velocity_ratio);
    CHECK(std::isfinite(m.position_ratio));
    CHECK(std::isfinite(m.velocity_ratio));
    // Seamless on this slow carry (0.77 to 1.12 when written); faster procedural carries are not yet (README "Long
    // trajectories").
    CHECK(m.position_ratio <= 1.5);
    CHECK(m.velocity_ratio <= 1.5);
  }
}
