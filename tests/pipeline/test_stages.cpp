// tests/pipeline/test_stages.cpp — the pipeline's stages called one by one (engine/pipeline/stages.h): each result
// has the shapes and sources it says, --inject enters through the overrides only, the stage hook at K−2 gets the
// generation's identity and object, and the stages run in order give what Engine::generate gives.
#include <doctest/doctest.h>

#include <cmath>

#include <nlohmann/json.hpp>

#include "engine/output/motion_npz.h"
#include "engine/pipeline/pipeline.h"
#include "engine/pipeline/stages.h"
#include "tests/pipeline/reduced_weights.h"
#include "tests/test_support.h"

using namespace stacom;

namespace {

const pipeline::Models& reduced_models() {
  static const pipeline::Models models = pipeline::load_models(test::reduced_weight_files());
  return models;
}

GenerateOptions few_steps() {
  GenerateOptions o;
  o.steps = 4;
  return o;
}

std::vector<std::string> lines;
const pipeline::LogFn keep_lines = [](const std::string& l) { lines.push_back(l); };
bool logged(const std::string& part) {
  for (const std::string& l : lines)
    if (l.find(part) != std::string::npos) return true;
  return false;
}

}  // namespace

TEST_CASE("stages: object features of the default box (window, samples, heuristic affordance, both BPS)") {
  const pipeline::Models& m = reduced_models();
  const ObjectInput object = default_object();
  lines.clear();
  const pipeline::ObjectFeatures f = pipeline::object_features(m, object, {}, false, keep_lines);
  CHECK(f.window.obj_pose.shape() == Shape{128, 4, 4});
  CHECK(f.net_pose.shape() == Shape{128, 4, 4});
  CHECK(f.source_frames == 128);
  CHECK(f.real_frames == 128);
  CHECK(f.points.shape() == Shape{pipeline::kDefaultAffordanceSamples, 3});
  CHECK(f.normals.shape() == f.points.shape());
  REQUIRE(f.affordance.shape() == Shape{pipeline::kDefaultAffordanceSamples});
  for (int64_t i = 0; i < f.affordance.numel(); ++i) {
    CHECK(f.affordance.data()[i] >= 0.05f - 1e-6f);
    CHECK(f.affordance.data()[i] <= 1.f + 1e-6f);
  }
  CHECK(logged("affordance: geometric heuristic"));
  CHECK(f.bps_contact.shape() == Shape{m.contact_basis.dim(0)});
  CHECK(f.bps_motion.shape() == Shape{m.motion_basis.dim(0)});
  // The object side has its own fixed seed: a second call gives the same bits.
  const pipeline::ObjectFeatures again = pipeline::object_features(m, object, {}, false, keep_lines);
  CHECK(test::compare(f.points, again.points).max_abs_diff == 0.0);
  CHECK(test::compare(f.bps_motion, again.bps_motion).max_abs_diff == 0.0);
}

TEST_CASE("stages: --inject enters through the overrides, checked against the object and the models") {
  const pipeline::Models& m = reduced_models();
  const ObjectInput object = default_object();
  const pipeline::Request request = pipeline::resolve_request(object, few_steps(), *m.velocity, false);
  pipeline::Injection inject;
  inject.surface_points = Tensor::full({16, 3}, 0.1f);
  CHECK_THROWS_WITH_AS(pipeline::overrides_from_injection(inject, "in.npz", m, object, request),
                       "in.npz: surface_points and surface_normals go together", InputError);
  inject.surface_normals = Tensor::full({16, 3}, 0.f);
  inject.bps = Tensor::full({m.motion_basis.dim(0)}, 0.25f);  // one `bps` fills both vectors
  const pipeline::Overrides o = pipeline::overrides_from_injection(inject, "in.npz", m, object, request);
  CHECK(o.surface_points.dim(0) == 16);
  CHECK(o.bps_contact.numel() == m.contact_basis.dim(0));
  CHECK(o.bps_motion.numel() == m.motion_basis.dim(0));
  lines.clear();
  const pipeline::ObjectFeatures f = pipeline::object_features(m, object, o, false, keep_lines);
  CHECK(f.points.dim(0) == 16);  // no affordance given: the injected samples set N
  CHECK(f.affordance.dim(0) == 16);
  CHECK(f.bps_motion.data()[0] == 0.25f);
  inject.x0 = Tensor::zeros({2, 128, 2, 235});  // the request has one sample
  CHECK_THROWS_AS(pipeline::overrides_from_injection(inject, "in.npz", m, object, request), InputError);
  inject.x0 = Tensor();
  inject.probe_x = Tensor::zeros({128, 2, 235});
  CHECK_THROWS_WITH_AS(pipeline::overrides_from_injection(inject, "in.npz", m, object, request),
                       "in.npz: probe_x needs probe_t", InputError);
}

TEST_CASE("stages: contacts from the regressor (sigmoid validity, logits kept) or from the object") {
  const pipeline::Models& m = reduced_models();
  ObjectInput object = default_object();
  const pipeline::ObjectFeatures f = pipeline::object_features(m, object, {}, false, keep_lines);
  lines.clear();
  const pipeline::Contacts regressed = pipeline::hand_contacts(m, object, f, {}, false, keep_lines);
  CHECK(logged("contacts: the contact regressor"));
  REQUIRE(regressed.logits.shape() == Shape{128, 2, 2});
  CHECK(regressed.inputs.points.shape() == Shape{128, 2, 2, 3});
  for (int64_t i = 0; i < regressed.logits.numel(); ++i)
    CHECK(regressed.inputs.valid.data()[i] == doctest::Approx(1.0 / (1.0 + std::exp(-regressed.logits.data()[i]))));
  object.contact_points = Tensor::full({128, 2, 2, 3}, 0.5f);
  object.contact_valid = Tensor::full({128, 2, 2}, 1.f);
  lines.clear();
  const pipeline::Contacts given = pipeline::hand_contacts(m, object, f, {}, false, keep_lines);
  CHECK(logged("contacts: from the contacts file"));
  CHECK(given.logits.empty());
  CHECK(given.inputs.points.data()[7] == 0.5f);
}

TEST_CASE("stages: the stage hook gets the seed, the sample rows, the object and decodable bodies") {
  const pipeline::Models& m = reduced_models();
  const ObjectInput object = default_object();
  GenerateOptions options = few_steps();
  options.seed = 77;
  const pipeline::Request request = pipeline::resolve_request(object, options, *m.velocity, false);
  const pipeline::ObjectFeatures f = pipeline::object_features(m, object, {}, false, keep_lines);
  const pipeline::Contacts c = pipeline::hand_contacts(m, object, f, {}, false, keep_lines);
  const pipeline::SamplingSetup setup = pipeline::setup_sampling(m, f, c, {}, request, options);
  CHECK(setup.x0.shape() == Shape{1, 128, 2, 235});
  CHECK(setup.options.steps == 4);

  sampling::GuidanceContext context;
  context.mean = &m.velocity->global_mean();
  context.std = &m.velocity->global_std();
  const sampling::VelocityFn velocity = [&](const Tensor& x, float t, Tensor& v) {
    Arena arena;
    m.velocity->velocity(setup.cond, x, t, v, arena);
  };
  sampling::StageInput identity;
  identity.seed = options.seed;
  identity.first_sample = 3;
  identity.obj_pose = &f.window.obj_pose;
  identity.object_mesh = &object.mesh;
  sampling::StageInput seen;
  size_t decoded_people = 0;
  const sampling::StageHook shift = [&](const sampling::StageInput& in, Tensor& x) {
    seen = in;
    decoded_people = sampling::decode_state(in, x)[0].size();
    for (int64_t i = 0; i < x.numel(); ++i) x.data()[i] += 1.f;
    sampling::StageResult r;
    r.name = "test shift";
    r.changed = true;
    r.warnings.push_back("shifted every value");
    return r;
  };
  const sampling::SampleResult plain =
      sampling::guided_sample(velocity, setup.x0, context, setup.options, {}, identity);
  const sampling::SampleResult shifted =
      sampling::guided_sample(velocity, setup.x0, context, setup.options, shift, identity);
  CHECK(seen.step == 2);
  CHECK(seen.steps == 4);
  CHECK(seen.seed == 77);
  CHECK(seen.first_sample == 3);
  CHECK(seen.obj_pose == &f.window.obj_pose);
  CHECK(seen.object_mesh == &object.mesh);
  CHECK(seen.context == &context);
  CHECK(decoded_people == 2);
  REQUIRE(shifted.stages.size() == 1);
  CHECK(shifted.stages[0].changed);
  CHECK(shifted.log.back() == "warning: shifted every value");
  REQUIRE(plain.stages.size() == 1);
  CHECK(plain.stages[0].name == "identity");
  CHECK_FALSE(plain.stages[0].changed);
  CHECK(test::compare(plain.out, shifted.out).max_abs_diff > 0.5);
}

TEST_CASE("stages: run in order they give Engine::generate's arrays and record, bit for bit") {
  const pipeline::Models& m = reduced_models();
  const ObjectInput object = default_object();
  const GenerateOptions options = few_steps();
  const pipeline::Request request = pipeline::resolve_request(object, options, *m.velocity, false);
  const pipeline::ObjectFeatures f = pipeline::object_features(m, object, {}, false, keep_lines);
  const pipeline::Contacts c = pipeline::hand_contacts(m, object, f, {}, false, keep_lines);
  const pipeline::SamplingSetup setup = pipeline::setup_sampling(m, f, c, {}, request, options);
  const sampling::SampleResult result = pipeline::run_sampler(
      m, object.mesh, f, c, setup, options, [](const Progress&) {}, keep_lines);
  Generation by_stages;
  pipeline::decode_generation(m, f, c, result, by_stages);
  const output::MotionMeta meta = pipeline::generation_record(m, request, setup, f, options, result);

  const Generation g = Engine::load(test::reduced_weight_files()).generate(object, options);
  CHECK(g.motion.joints == by_stages.motion.joints);
  CHECK(g.motion.transl == by_stages.motion.transl);
  CHECK(g.motion.contact_valid == by_stages.motion.contact_valid);
  CHECK(g.rotations == by_stages.rotations);
  CHECK(g.motion.meta_json == output::make_motion_meta(meta));
  // The typed record is what the file's JSON says.
  const nlohmann::json j = nlohmann::json::parse(g.motion.meta_json);
  REQUIRE(g.meta.generation.has_value());
  CHECK(j["steps"] == g.meta.steps);
  CHECK(j["seed"] == g.meta.seed);
  CHECK(j["trained_weights"] == g.meta.generation->trained_weights);
  CHECK(j["samples"] == 1);
  CHECK(j["physics"] == "off");
  CHECK(j["guidance"]["contact"] == doctest::Approx(setup.options.contact_weight));
}

TEST_CASE("stages: the request is validated before any stage runs") {
  const pipeline::Models& m = reduced_models();
  ObjectInput object = default_object();
  GenerateOptions options = few_steps();
  options.samples = 0;
  CHECK_THROWS_WITH_AS(pipeline::resolve_request(object, options, *m.velocity, false),
                       "--batch: expected 1..1024 samples, got 0", InputError);
  options = few_steps();
  options.prior_guidance = 1.f;
  CHECK_THROWS_AS(pipeline::resolve_request(object, options, *m.velocity, false), InputError);
  CHECK(pipeline::resolve_request(object, options, *m.velocity, true).prior == 1.f);
  options = few_steps();
  object.given_poses = Tensor::zeros({3, 4, 4});
  CHECK_THROWS_AS(pipeline::resolve_request(object, options, *m.velocity, false), InputError);
}
