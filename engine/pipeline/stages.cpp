// engine/pipeline/stages.cpp — the stages of a generation (see stages.h): overrides, object features, contacts,
// the sampler's set-up and run, decoding, the record and the dump.
#include "engine/pipeline/stages.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "engine/features/affordance_heuristic.h"
#include "engine/geometry/bps.h"
#include "engine/geometry/sampling.h"
#include "engine/pipeline/pipeline.h"
#include "engine/random.h"
#include "engine/sampling/velocity_vjp.h"
#include "engine/stability/stage.h"

namespace stacom::pipeline {

using features::kFeatureDim;
using features::kWindowFrames;

namespace {

// A tensor's shape must be `expected`; `what` names the file and field for the message.
void require_shape(const Tensor& t, const Shape& expected, const std::string& what) {
  if (t.shape() != expected) throw InputError(what + ": expected shape " + expected.str() + ", got " + t.shape().str());
}

// The contact model's N: the given affordance's length, else the release demo's 1024.
int64_t surface_sample_count(const ObjectInput& object, const Overrides& overrides) {
  if (!overrides.affordance.empty()) return overrides.affordance.dim(0);
  return object.affordance.empty() ? kDefaultAffordanceSamples : object.affordance.dim(0);
}

}  // namespace

Tensor window_frames(const Tensor& source, int64_t length, int64_t begin) {
  Shape shape = source.shape();
  shape[0] = length;
  Tensor w(shape);
  const int64_t per = source.numel() / std::max<int64_t>(source.dim(0), 1);
  const int64_t copy = std::clamp<int64_t>(source.dim(0) - begin, 0, length);
  std::copy(source.data() + begin * per, source.data() + (begin + copy) * per, w.data());
  return w;
}

// ---------------------------------------------------------------------------------------------------------
// --inject
// ---------------------------------------------------------------------------------------------------------
Overrides overrides_from_injection(const Injection& inject, const std::string& path, const Models& models,
                                   const ObjectInput& object, const Request& request) {
  Overrides o;
  const int64_t T = kWindowFrames;
  o.affordance = inject.affordance;
  if (!inject.surface_points.empty() || !inject.surface_normals.empty()) {
    if (inject.surface_points.empty() || inject.surface_normals.empty())
      throw InputError(path + ": surface_points and surface_normals go together");
    require_shape(inject.surface_normals, inject.surface_points.shape(), path + ": surface_normals");
    const int64_t n = surface_sample_count(object, o);
    const bool scores_given = !(object.affordance.empty() && inject.affordance.empty());
    if (inject.surface_points.dim(0) != n && scores_given)
      throw InputError(path + ": surface_points has " + std::to_string(inject.surface_points.dim(0)) +
                       " points, the affordance " + std::to_string(n));
    o.surface_points = inject.surface_points;
    o.surface_normals = inject.surface_normals;
  }
  for (auto [given, basis, out, key] :
       {std::tuple{&inject.bps_contact, &models.contact_basis, &o.bps_contact, "bps_contact"},
        std::tuple{&inject.bps_motion, &models.motion_basis, &o.bps_motion, "bps_motion"}}) {
    const Tensor& any = given->empty() ? inject.bps : *given;
    if (any.empty()) continue;
    require_shape(any, Shape{basis->dim(0)}, path + ": " + key);
    *out = any;
  }
  if (!inject.contact_points.empty() || !inject.contact_valid.empty()) {
    if (inject.contact_points.empty() || inject.contact_valid.empty())
      throw InputError(path + ": contact_points and contact_valid go together");
    require_shape(inject.contact_points, Shape{T, 2, 2, 3}, path + ": contact_points");
    require_shape(inject.contact_valid, Shape{T, 2, 2}, path + ": contact_valid");
    o.contact_points = inject.contact_points;
    o.contact_valid = inject.contact_valid;
  }
  if (!inject.x0.empty()) {
    require_shape(inject.x0, Shape{request.samples, T, 2, kFeatureDim}, path + ": x0");
    o.x0 = inject.x0;
  }
  if (!inject.probe_x.empty()) {
    if (!inject.has_probe_t) throw InputError(path + ": probe_x needs probe_t");
    require_shape(inject.probe_x, Shape{T, 2, kFeatureDim}, path + ": probe_x");
    o.probe_x = inject.probe_x;
    o.probe_t = inject.probe_t;
  }
  return o;
}

// ---------------------------------------------------------------------------------------------------------
// Object features
// ---------------------------------------------------------------------------------------------------------
ObjectFeatures object_features(const Models& models, const ObjectInput& object, const Overrides& overrides,
                               bool mask_padded_frames, const LogFn& log) {
  const int64_t T = kWindowFrames;
  ObjectFeatures f;
  f.window = features::object_window(object.poses, object.frame_valid, 0, T);
  f.net_pose = window_frames(object.given_poses.empty() ? object.poses : object.given_poses, T);
  f.source_frames = object.poses.dim(0);
  f.real_frames = std::min(f.source_frames, T);
  if (f.source_frames > T)
    log("trajectory: " + std::to_string(f.source_frames) +
        " frames, trimmed to the first 128 (--first-window: one window, as the release does)");
  else if (f.source_frames < T)
    log("trajectory: " + std::to_string(f.source_frames) + " frames, padded to 128 with all-zero poses marked invalid" +
        std::string(mask_padded_frames ? "; padded frames masked out of the contacts and the smoothness term"
                                       : "; conditioned and guided like real frames, as the release"));

  if (!overrides.surface_points.empty()) {
    f.points = overrides.surface_points;
    f.normals = overrides.surface_normals;
  } else {
    Rng rng(kGeometrySeed, kGeometryStreamContactSamples);
    const geometry::SurfaceSamples drawn =
        geometry::sample_surface(object.mesh, surface_sample_count(object, overrides), rng);
    f.points = drawn.points;
    f.normals = drawn.normals;
  }
  f.affordance = !overrides.affordance.empty() ? overrides.affordance : object.affordance;
  if (f.affordance.empty()) {
    f.affordance = features::heuristic_affordance(f.points, f.normals, f.net_pose);  // it feeds the contact regressor
    log("affordance: geometric heuristic (side faces near the top high, bottom low; "
        "engine/features/affordance_heuristic.h), no affordance network");
  } else if (f.affordance.dim(0) != f.points.dim(0)) {
    throw InputError("affordance: " + std::to_string(f.affordance.dim(0)) + " scores for " +
                     std::to_string(f.points.dim(0)) + " surface points");
  }
  const auto bps_for = [&](const Tensor& given, const Tensor& basis, uint64_t stream) {
    if (!given.empty()) return given;
    Rng rng(kGeometrySeed, stream);
    return geometry::object_bps(object.mesh, basis, rng);
  };
  f.bps_contact = bps_for(overrides.bps_contact, models.contact_basis, kGeometryStreamContactBps);
  f.bps_motion = bps_for(overrides.bps_motion, models.motion_basis, kGeometryStreamMotionBps);
  return f;
}

// ---------------------------------------------------------------------------------------------------------
// Contacts
// ---------------------------------------------------------------------------------------------------------
Contacts hand_contacts(const Models& models, const ObjectInput& object, const ObjectFeatures& f,
                       const Overrides& overrides, bool mask_padded_frames, const LogFn& log) {
  const int64_t T = kWindowFrames;
  Contacts c;
  Tensor points, valid;  // (T, 2, 2, 3), (T, 2, 2)
  if (!overrides.contact_points.empty()) {
    points = overrides.contact_points;
    valid = overrides.contact_valid;
    log("contacts: injected");
  } else if (!object.contact_points.empty()) {
    points = window_frames(object.contact_points, T);
    valid = window_frames(object.contact_valid, T);
    log("contacts: from the contacts file");
  } else {
    const Tensor obj_points = features::contact_object_points(f.net_pose, f.points, f.normals, f.affordance);
    const models::ContactRegressor::Output out = models.contact->forward(f.bps_contact, f.net_pose, obj_points);
    points = out.points;
    valid = Tensor(out.logits.shape());
    for (int64_t i = 0; i < out.logits.numel(); ++i) valid.data()[i] = 1.f / (1.f + std::exp(-out.logits.data()[i]));
    c.logits = out.logits;
    log("contacts: the contact regressor (validity = sigmoid probabilities, not thresholded, as the release)");
  }
  c.inputs = features::make_contact_inputs(points, valid, mask_padded_frames ? f.window.valid : std::vector<uint8_t>{});
  return c;
}

// ---------------------------------------------------------------------------------------------------------
// Sampling
// ---------------------------------------------------------------------------------------------------------
SamplingSetup setup_sampling(const Models& models, const ObjectFeatures& f, const Contacts& contacts,
                             const Overrides& overrides, const Request& request, const GenerateOptions& options) {
  const models::VelocityTransformer& net = *models.velocity;
  SamplingSetup s;
  s.cond =
      net.condition(f.net_pose, f.bps_motion, contacts.inputs.points, contacts.inputs.valid, contacts.inputs.normals);
  s.x0 = overrides.x0.empty() ? sampling::make_noise(options.seed, request.samples, kWindowFrames) : overrides.x0;
  // K, the guidance weights and the guidance target come with the weights (config.sampler of the manifest);
  // options override them.
  sampling::SamplerOptions& so = s.options;
  so = sampling::defaults_for(net.config());
  so.steps = request.steps;
  if (options.contact_guidance >= 0) so.contact_weight = options.contact_guidance;
  if (options.smooth_guidance >= 0) so.smooth_weight = options.smooth_guidance;
  so.prior_weight = request.prior;
  so.hand_order = options.release_hand_order ? features::HandOrder::Release : features::HandOrder::Storage;
  so.mask_padded_frames = options.mask_padded_frames;
  so.record_steps = !options.dump.empty();
  return s;
}

namespace {

// The stability stage on the sampler's normalised state x (S, T, 2, 235), in place.
sampling::StageResult physics_stage(const stability::StageOptions& options, double object_mass,
                                    features::HandOrder order, const sampling::StageInput& in, Tensor& x) {
  sampling::StageResult r;
  r.name = std::string("physics (") + stability::preset_name(options.preset) + ")";
  const sampling::GuidanceContext& context = *in.context;
  if (!in.object_mesh || !in.obj_pose || !context.body || !context.contact_points || !context.contact_valid) {
    r.warnings.push_back("physics: no object mesh, trajectory or contacts reached the stage; it is skipped");
    return r;
  }
  const int64_t S = x.dim(0), T = x.dim(1);
  int64_t frames = 0;
  while (frames < T && (context.frame_valid.empty() || context.frame_valid[size_t(frames)])) ++frames;
  if (frames < 2) {
    r.warnings.push_back("physics: fewer than 2 valid frames; the stage is skipped");
    return r;
  }
  stability::StageObject object;
  try {
    object.body = stability::object_body(*in.object_mesh, object_mass);
  } catch (const std::exception& e) {
    r.warnings.push_back(std::string("physics: the object has no physics body (") + e.what() + "); skipped");
    return r;
  }
  const Tensor poses = in.obj_pose->contiguous();  // (T, 4, 4)
  object.position.resize(size_t(frames));
  object.orientation.resize(size_t(frames));
  for (int64_t t = 0; t < frames; ++t)
    stability::object_pose_from_matrix(poses.data() + t * 16, object.position[size_t(t)],
                                       object.orientation[size_t(t)]);

  std::vector<std::vector<features::PersonParams>> decoded = sampling::decode_state(in, x);
  std::vector<stability::StageSample> samples(static_cast<size_t>(S));
  for (int64_t s = 0; s < S; ++s)
    for (int64_t p = 0; p < 2; ++p) {
      const features::PersonParams& params = decoded[size_t(s)][size_t(p)];
      stability::StagePerson& person = samples[size_t(s)][size_t(p)];
      person.betas.assign(features::kNumBetas, 0.f);
      for (int b = 0; b < features::kNumBetas; ++b) {
        double sum = 0;
        for (int64_t t = 0; t < frames; ++t) sum += params.betas.at(t, b);
        person.betas[size_t(b)] = float(sum / double(frames));
      }
      for (int64_t t = 0; t < frames; ++t) {
        std::vector<Eigen::Quaterniond> local;
        for (int j = 0; j < body::kSmplxBodyJoints; ++j) {
          const float* R = params.rotations.data() + (t * features::kPoseJoints + j) * 9;
          Eigen::Matrix3d M;
          for (int i = 0; i < 9; ++i) M(i / 3, i % 3) = R[i];
          local.emplace_back(M);
        }
        person.local.push_back(std::move(local));
        person.transl.emplace_back(params.transl.at(t, 0), params.transl.at(t, 1), params.transl.at(t, 2));
        std::array<Eigen::Vector3d, 2> points;
        std::array<float, 2> valid{};
        for (int h = 0; h < 2; ++h) {
          for (int c = 0; c < 3; ++c) points[size_t(h)][c] = context.contact_points->at(t, p, h, c);
          valid[size_t(h)] = context.contact_valid->at(t, p, h);
        }
        person.contact_point.push_back(points);
        person.contact_valid.push_back(valid);
      }
      // The side each slot's wrist is on, as the guidance pulls it (features::halpe_keypoint_for_slot).
      for (int h = 0; h < 2; ++h)
        person.slot_wrist[size_t(h)] = features::halpe_keypoint_for_slot(h, order) == features::kHalpeLeftWrist
                                           ? stability::kLeftWrist
                                           : stability::kRightWrist;
    }
  const std::vector<stability::StageSample> unrefined = samples;
  const stability::StageReport report =
      stability::run_stability_stage(*context.body, samples, object, frames, in.seed, in.first_sample, options);

  // Write back every frame the stage changed (the refined ones, and those its corrections spread to): the 6D of all
  // 24 joints re-encoded (as the release does for its refined frames) and transl, normalised.
  constexpr int64_t F = features::kFeatureDim;
  const auto changed = [&](int64_t s, int64_t t) {
    for (size_t p = 0; p < 2; ++p) {
      const stability::StagePerson &a = samples[size_t(s)][p], &b = unrefined[size_t(s)][p];
      if (a.transl[size_t(t)] != b.transl[size_t(t)]) return true;
      for (size_t j = 0; j < a.local[size_t(t)].size(); ++j)
        if (a.local[size_t(t)][j].coeffs() != b.local[size_t(t)][j].coeffs()) return true;
    }
    return false;
  };
  for (int64_t s = 0; s < S; ++s)
    for (int64_t t = 0; t < frames; ++t) {
      if (!changed(s, t)) continue;
      for (int64_t p = 0; p < 2; ++p) {
        features::PersonParams& params = decoded[size_t(s)][size_t(p)];
        const stability::StagePerson& person = samples[size_t(s)][size_t(p)];
        for (int j = 0; j < body::kSmplxBodyJoints; ++j) {
          const Eigen::Matrix<double, 3, 3, Eigen::RowMajor> M = person.local[size_t(t)][size_t(j)].toRotationMatrix();
          for (int i = 0; i < 9; ++i)
            params.rotations.data()[(t * features::kPoseJoints + j) * 9 + i] = float(M.data()[i]);
        }
        for (int c = 0; c < 3; ++c) params.transl.at(t, c) = float(person.transl[size_t(t)][c]);
        const Tensor row = params.rotations.slice(0, t, t + 1).contiguous();
        Tensor encoded =
            features::encode_person(row, Tensor(), params.transl.slice(0, t, t + 1).contiguous(), Tensor());
        features::normalise(encoded, *context.mean, *context.std);
        float* dst = x.data() + ((s * T + t) * 2 + p) * F;
        for (int64_t i = 0; i < features::kTranslBegin + 3; ++i)
          if (i < features::kBetasBegin || i >= features::kTranslBegin) dst[i] = encoded.data()[i];
      }
    }
  if (options.smoothing_sigma > 0)
    for (int64_t s = 0; s < S; ++s)
      for (int64_t p = 0; p < 2; ++p)
        for (int j : stability::kSmoothedJoints)
          for (int k = 0; k < 6; ++k)
            stability::gaussian_filter_1d(x.data() + (s * T * 2 + p) * F + 6 * j + k, frames, 2 * F,
                                          options.smoothing_sigma);
  r.changed = report.refined > 0 || options.smoothing_sigma > 0;
  r.log.push_back(r.name + ": " + report.summary());
  if (report.frames.empty())
    r.warnings.push_back("physics: no frame has a contact valid above " + std::to_string(options.contact_threshold) +
                         "; nothing was refined");
  constexpr size_t kListed = 12;
  for (size_t i = 0; i < report.warnings.size() && i < kListed; ++i) r.warnings.push_back(report.warnings[i]);
  if (report.warnings.size() > kListed)
    r.warnings.push_back("physics: " + std::to_string(report.warnings.size() - kListed) + " more warnings like these");
  return r;
}

}  // namespace

sampling::StageHook stage_hook_for(const GenerateOptions& options, const ProgressFn& progress) {
  if (options.physics.preset.empty()) return sampling::identity_stage_hook();
  stability::StageOptions stage;
  try {
    stage = stability::stage_options_from(options.physics);
  } catch (const std::invalid_argument& e) {
    throw InputError(e.what());
  }
  if (progress)
    stage.progress = [progress](int done, int total, const std::string& rate) {
      progress({"physics", done, total, rate});
    };
  const double mass = options.physics.object_mass;
  const features::HandOrder order =
      options.release_hand_order ? features::HandOrder::Release : features::HandOrder::Storage;
  return [stage, mass, order](const sampling::StageInput& in, Tensor& x) {
    return physics_stage(stage, mass, order, in, x);
  };
}

sampling::SampleResult run_sampler(const Models& models, const geometry::TriMesh& mesh, const ObjectFeatures& f,
                                   const Contacts& contacts, const SamplingSetup& setup, const GenerateOptions& options,
                                   const ProgressFn& progress, const LogFn& log, const sampling::HeldFrames* held) {
  const models::VelocityTransformer& net = *models.velocity;
  const sampling::SamplerOptions& so = setup.options;
  sampling::GuidanceContext context;
  context.body = models.body;
  context.halpe = models.halpe;
  context.mean = &net.global_mean();
  context.std = &net.global_std();
  context.contact_points = &contacts.inputs.points;
  context.contact_valid = &contacts.inputs.valid;
  context.frame_valid = f.window.valid;
  context.body_disc = models.body_disc ? &*models.body_disc : nullptr;
  context.interaction_disc = models.interaction_disc ? &*models.interaction_disc : nullptr;
  // The sampler evaluates the network once per Euler step (through one of the two functions below, by the
  // guidance target), so counting calls is counting steps.
  int calls = 0;
  Arena arena;
  const sampling::VelocityFn velocity = [&](const Tensor& x, float t, Tensor& v) {
    progress({"sampling", calls++, so.steps, {}});
    net.velocity(setup.cond, x, t, v, arena);
  };
  if (so.guidance_target == sampling::GuidanceTarget::PredictedClean) {
    const sampling::VelocityVjpFn vjp = sampling::tape_velocity_vjp(
        [&](Tape& tape, Var x, float t) { return net.velocity_tape(tape, setup.cond, x, t); });
    context.velocity_vjp = [&, vjp](const Tensor& x, float t) {
      progress({"sampling", calls++, so.steps, {}});
      return vjp(x, t);
    };
    log("guidance: on the predicted clean sample x1_hat (the weights' manifest asks for it)");
  }
  char line[160];
  std::snprintf(line, sizeof line,
                "sampling: %d Euler steps, %lld sample(s), seed %llu, guidance contact %g smooth %g prior %g", so.steps,
                static_cast<long long>(setup.x0.dim(0)), static_cast<unsigned long long>(options.seed),
                so.contact_weight, so.smooth_weight, so.prior_weight);
  log(line);
  sampling::StageInput stage;
  stage.seed = options.seed;
  stage.first_sample = 0;
  stage.obj_pose = &f.window.obj_pose;
  stage.object_mesh = &mesh;
  sampling::SampleResult result =
      sampling::guided_sample(velocity, setup.x0, context, so, stage_hook_for(options, progress), stage, held);
  progress({"sampling", so.steps, so.steps, {}});
  for (const std::string& l : result.log) log(l);
  return result;
}

// ---------------------------------------------------------------------------------------------------------
// Decoding
// ---------------------------------------------------------------------------------------------------------
void decode_motion(const body::BodyModel& body, const Tensor& out, const std::vector<uint8_t>& frame_valid,
                   output::MotionFile& motion, std::vector<float>& rotations) {
  const int64_t S = out.dim(0), T = out.dim(1);
  constexpr int64_t P = features::kPersons, J = body::kSmplxBodyJoints;
  rotations.assign(size_t(S * P * T * J * 9), 0.f);
  for (int64_t s = 0; s < S; ++s)
    for (int64_t p = 0; p < P; ++p) {
      const Tensor person = out.select(0, s).select(1, p).contiguous();  // (T, 235)
      const features::PersonParams params = features::decode_person(person);
      const int64_t sp = s * P + p;
      // betas: the mean over valid frames of the per-frame prediction (README: motion.npz), one shape per person.
      double sum[features::kNumBetas] = {};
      int64_t counted = 0;
      for (int64_t t = 0; t < T; ++t) {
        if (!frame_valid.empty() && !frame_valid[size_t(t)]) continue;
        ++counted;
        for (int b = 0; b < features::kNumBetas; ++b) sum[b] += params.betas.at(t, b);
      }
      Tensor betas({T, features::kNumBetas});  // betas: (T, 10) the mean, repeated for the body forward
      for (int b = 0; b < features::kNumBetas; ++b) {
        const float mean = counted ? float(sum[b] / double(counted)) : 0.f;
        motion.betas[size_t(sp * features::kNumBetas + b)] = mean;
        for (int64_t t = 0; t < T; ++t) betas.at(t, b) = mean;
      }
      Tensor rot({T, J, 9});  // rot: (T, 22, 9) the body's joints (the release drops SMPL joints 22/23)
      for (int64_t t = 0; t < T; ++t) {
        for (int64_t j = 0; j < J; ++j)
          for (int k = 0; k < 9; ++k)
            rot.data()[(t * J + j) * 9 + k] = params.rotations.data()[(t * features::kPoseJoints + j) * 9 + k];
        for (int c = 0; c < 3; ++c) {
          motion.global_orient[size_t((sp * T + t) * 3 + c)] = params.pose_axis_angle.at(t, 0, c);
          motion.transl[size_t((sp * T + t) * 3 + c)] = params.transl.at(t, c);
        }
        for (int64_t j = 1; j < J; ++j)
          for (int c = 0; c < 3; ++c)
            motion.body_pose[size_t(((sp * T + t) * (J - 1) + (j - 1)) * 3 + c)] = params.pose_axis_angle.at(t, j, c);
      }
      std::copy(rot.data(), rot.data() + rot.numel(), rotations.begin() + sp * T * J * 9);
      // joints: (T, 55, 3), posed a window's worth of frames at a time (a long motion's working set stays that of
      // one window); a body with fewer joints than SMPL-X leaves the rest at zero.
      for (int64_t begin = 0; begin < T; begin += features::kWindowFrames) {
        const int64_t end = std::min(T, begin + features::kWindowFrames);
        const body::BodyOutputs bo =
            body::body_forward(body, rot.slice(0, begin, end).contiguous(), betas.slice(0, begin, end).contiguous(),
                               params.transl.slice(0, begin, end).contiguous(), {});
        const int64_t joints = std::min<int64_t>(bo.joints.dim(1), output::kMotionJoints);
        for (int64_t t = begin; t < end; ++t)
          for (int64_t j = 0; j < joints; ++j)
            for (int c = 0; c < 3; ++c)
              motion.joints[size_t(((sp * T + t) * output::kMotionJoints + j) * 3 + c)] = bo.joints.at(t - begin, j, c);
      }
    }
}

void decode_generation(const Models& models, const ObjectFeatures& f, const Contacts& contacts,
                       const sampling::SampleResult& result, Generation& g) {
  g.real_frames = f.real_frames;
  assemble_generation(*models.body, result.out, f.window.valid, f.window.obj_pose, contacts.inputs.points,
                      contacts.inputs.valid, g);
}

void assemble_generation(const body::BodyModel& body, const Tensor& out, const std::vector<uint8_t>& valid,
                         const Tensor& obj_pose, const Tensor& points, const Tensor& probability, Generation& g) {
  const int64_t S = out.dim(0), T = out.dim(1);
  g.motion = output::MotionFile::zeros(S, T);
  decode_motion(body, out, valid, g.motion, g.rotations);
  for (int64_t t = 0; t < T; ++t) g.motion.valid[size_t(t)] = valid[size_t(t)];
  std::copy(obj_pose.data(), obj_pose.data() + T * 16, g.motion.object_poses.begin());
  const int64_t per_sample = T * 2 * 2;
  for (int64_t s = 0; s < S; ++s)
    for (int64_t i = 0; i < per_sample; ++i) {
      for (int c = 0; c < 3; ++c)
        g.motion.contact_points[size_t((s * per_sample + i) * 3 + c)] = points.data()[i * 3 + c];
      // a padded frame carries no contacts in the outputs, whatever the guidance pulled towards there
      const bool real = valid[size_t(i / 4)] != 0;
      g.motion.contact_valid[size_t(s * per_sample + i)] = real && probability.data()[i] > 0.5f ? 1.f : 0.f;
    }
}

// ---------------------------------------------------------------------------------------------------------
// The record and the dump
// ---------------------------------------------------------------------------------------------------------
output::MotionMeta generation_record(const Models& models, const Request& request, const SamplingSetup& setup,
                                     const ObjectFeatures& f, const GenerateOptions& options,
                                     const sampling::SampleResult& result) {
  output::MotionMeta meta{options.seed, request.steps, "release", models.motion_provenance, std::nullopt};
  output::GenerationRecord& r = meta.generation.emplace();
  r.samples = request.samples;
  r.contact_weights_provenance = models.contact_provenance;
  r.contact_guidance = setup.options.contact_weight;
  r.smooth_guidance = setup.options.smooth_weight;
  r.prior_guidance = setup.options.prior_weight;
  r.physics = "off";
  std::string ran;  // one line per stage run, joined by " | " (a long trajectory runs one per window)
  for (const sampling::StageResult& stage : result.stages) {
    if (stage.name == "identity") continue;
    ran += (ran.empty() ? "" : " | ") + (stage.log.empty() ? stage.name : stage.log.front());
    r.physics_warnings.insert(r.physics_warnings.end(), stage.warnings.begin(), stage.warnings.end());
  }
  if (!ran.empty()) r.physics = ran;
  r.trained_weights = !models.untrained;
  r.source_frames = f.source_frames;
  r.mask_padded_frames = options.mask_padded_frames;
  if (models.body_state) {
    r.body_state_applied = models.body_state->summary;
    r.body_state_pose = models.body_state->default_pose;
    r.body_state_expression = models.body_state->expression;
  }
  r.contact_valid_threshold = 0.5;
  return meta;
}

void write_intermediates(const std::string& path, const Models& models, const Contacts& contacts,
                         const SamplingSetup& setup, sampling::SampleResult& result, const Overrides& overrides) {
  const int64_t T = kWindowFrames;
  Dump dump;
  dump.contact_points = contacts.inputs.points;
  dump.contact_logits = contacts.logits;
  dump.cond = setup.cond.cond;
  dump.obj_tokens = setup.cond.obj_tokens;
  dump.x_steps = std::move(result.x_steps);
  dump.v_steps = std::move(result.v_steps);
  dump.out = result.out;
  if (!overrides.probe_x.empty())
    dump.probe_velocity =
        models.velocity->velocity(setup.cond, overrides.probe_x.reshape({1, T, 2, kFeatureDim}), overrides.probe_t)
            .reshape({T, 2, kFeatureDim});
  try {
    write_dump(path, dump);
  } catch (const std::exception& ex) {
    throw OutputError(std::string("--dump: ") + ex.what());
  }
}

}  // namespace stacom::pipeline
