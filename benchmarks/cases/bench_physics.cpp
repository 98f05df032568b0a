// benchmarks/cases/bench_physics.cpp — the stability stage's units of work, on one thread:
//   physics_rollout_release   one rollout as the release runs it per CMA-ES sample: restore the saved world (two
//                             stand-in humanoids of 22 capsules under PD, roots kinematic, and a 5 kg box between
//                             them), then 8 control steps + 12 look-ahead steps at 240 Hz (20 QuickSteps);
//                             1 / median = rollouts per second per core;
//   cmaes_generation_60       one CMA-ES generation (ask + tell) in the release's 60 free dimensions, λ = 12;
//   stability_stage_128       the whole stability stage (engine/stability/stage.h, release preset and budget) on a
//                             128-frame procedural sequence (`stacom synth` seed 1's first written candidate), every
//                             frame taken as a contact frame as the release's demo does (its sigmoid validities are
//                             all > 0): every 3rd of 128 = 43 frames × 240 rollouts = 10,320 rollouts, on the run's
//                             threads (the figure: 2 threads, ≤ 10 s).
#include <memory>

#include "benchmarks/harness.h"
#include "engine/body/synthetic_body.h"
#include "engine/stability/humanoid_spec.h"
#include "engine/stability/motion_stage.h"
#include "engine/stability/stage.h"
#include "engine/synth/dataset.h"
#include "physics/cmaes.h"
#include "physics/humanoid.h"
#include "physics/world.h"

namespace {

using namespace stacom;
using namespace stacom::bench;

STACOM_BENCH_CASE(physics_rollout_release) {
  Case c;
  c.name = "physics_rollout_release";
  c.description = "restore + 20 QuickSteps at 240 Hz: two 22-capsule humanoids under PD and a 5 kg box";
  c.setup = [](const Context&) {
    struct State {
      physics::World world;
      std::unique_ptr<physics::Humanoid> a, b;
      physics::WorldState saved;
    };
    auto st = std::make_shared<State>();
    float betas[10] = {};
    const physics::HumanoidSpec spec = stability::humanoid_spec(body::default_body_model(), betas, 10);
    double lowest = 1e9;
    for (const auto& g : spec.segments) lowest = std::min({lowest, g.a.y() - g.radius, g.b.y() - g.radius});
    st->world.add_box({0.6, 0.45, 0.4}, 5.0, {0, 0.225, 0});
    st->a = std::make_unique<physics::Humanoid>(st->world, spec, true, Eigen::Vector3d(0.6, -lowest + 0.002, 0));
    st->b = std::make_unique<physics::Humanoid>(st->world, spec, true, Eigen::Vector3d(-0.6, -lowest + 0.002, 0));
    std::vector<Eigen::Quaterniond> pose(spec.segments.size(), Eigen::Quaterniond::Identity());
    pose[16] = Eigen::AngleAxisd(-1.3, Eigen::Vector3d::UnitZ());
    pose[17] = Eigen::AngleAxisd(1.3, Eigen::Vector3d::UnitZ());
    st->a->set_pose(pose, st->a->joint_position(0));
    st->b->set_pose(pose, st->b->joint_position(0));
    st->saved = st->world.save();
    return Work([st] {
      st->world.restore(st->saved);
      for (int step = 0; step < 20; ++step) {
        st->a->apply_control();
        st->b->apply_control();
        st->world.step();
      }
    });
  };
  return c;
}

STACOM_BENCH_CASE(cmaes_generation_60) {
  Case c;
  c.name = "cmaes_generation_60";
  c.description = "one CMA-ES generation (ask + tell), 60 dimensions, lambda 12";
  c.setup = [](const Context&) {
    physics::CmaesOptions o;
    o.mean.assign(60, 0.0);
    o.sigma = 0.3;
    o.lambda = 12;
    o.max_generations = 1'000'000'000;
    o.max_evaluations = int64_t(1) << 40;
    o.tol_x = 0;
    o.tol_fun = 0;
    auto es = std::make_shared<physics::Cmaes>(o);
    return Work([es] {
      const auto& X = es->ask();
      std::vector<double> f(X.size());
      for (size_t k = 0; k < X.size(); ++k) {
        double s = 0;
        for (double v : X[k]) s += v * v;
        f[k] = s;
      }
      es->tell(f);
    });
  };
  return c;
}

STACOM_BENCH_CASE(stability_stage_128) {
  Case c;
  c.name = "stability_stage_128";
  c.description = "the stability stage, release preset: 43 of 128 frames x 240 rollouts, on the run's threads";
  c.max_reps = 3;
  c.setup = [](const Context& context) {
    synth::DatasetJob job;
    job.count = 8;
    synth::Sequence q;
    for (const synth::Candidate& k : synth::job_candidates(job)) {
      q = synth::make_sequence(body::default_body_model(), synth::catalogue_object(job.seed, k.object_index), k.type,
                               job.seed, k.number);
      if (q.rejected.empty()) break;
    }
    struct State {
      std::vector<stability::StageSample> samples;
      stability::StageObject object;
      stability::StageOptions options;
      int64_t frames = 0;
    };
    auto st = std::make_shared<State>();
    st->frames = stability::motion_valid_frames(q.motion);
    st->samples = {stability::stage_sample_from_motion(q.motion, 0)};
    st->object = stability::stage_object_from_motion(q.motion, q.object.mesh, stability::kDefaultObjectMass, 0);
    st->options = stability::stage_options_for(stability::PhysicsPreset::Release);
    st->options.contact_threshold = -1.0;  // every frame, as the release's "> 0" on sigmoid probabilities
    st->options.threads = context.threads;
    return Work([st] {
      std::vector<stability::StageSample> samples = st->samples;
      const stability::StageReport r = stability::run_stability_stage(body::default_body_model(), samples, st->object,
                                                                      st->frames, 1, 0, st->options);
      do_not_optimise(&r);
    });
  };
  return c;
}

}  // namespace
