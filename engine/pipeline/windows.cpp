// engine/pipeline/windows.cpp — long trajectories as overlapping windows (see windows.h).
#include "engine/pipeline/windows.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <stdexcept>
#include <string>

#include <Eigen/Geometry>

#include "engine/body/rotations.h"

namespace stacom::pipeline {

using features::kFeatureDim;
using features::kWindowFrames;

WindowPlan plan_windows(int64_t frames, int64_t overlap) {
  const int64_t L = kWindowFrames;
  if (frames <= L) throw std::invalid_argument("plan_windows: a trajectory of at most 128 frames is one window");
  if (overlap < 1 || overlap >= L) throw std::invalid_argument("plan_windows: the overlap must be in 1..127 frames");
  WindowPlan plan;
  plan.length = L;
  plan.overlap = overlap;
  plan.held = std::max<int64_t>(1, overlap / 4);
  const int64_t stride = L - overlap;
  const int64_t n = (frames - overlap + stride - 1) / stride;  // ≥ 2 since frames > L
  // Starts i·(frames − L)/(n − 1), floored: consecutive ones differ by at most ceil((frames − L)/(n − 1)) ≤ stride.
  for (int64_t i = 0; i < n; ++i) plan.starts.push_back(i * (frames - L) / (n - 1));
  return plan;
}

namespace {

// The object's floor-plane position (x, z) at the first valid frame of [begin, begin + length), or (0, 0).
std::array<float, 2> floor_position(const ObjectInput& object, int64_t begin, int64_t length) {
  for (int64_t t = begin; t < std::min(begin + length, object.poses.dim(0)); ++t)
    if (object.frame_valid.empty() || object.frame_valid[size_t(t)])
      return {object.poses.at(t, 0, 3), object.poses.at(t, 2, 3)};
  return {0.f, 0.f};
}

// Frames [begin, begin + L) of the object, moved by −shift on the floor plane (padding frames stay all-zero); no
// mesh (the windows share the first one's surface samples and BPS).
ObjectInput window_object(const ObjectInput& object, int64_t begin, std::array<float, 2> shift) {
  const int64_t L = kWindowFrames;
  ObjectInput w;
  w.name = object.name;
  const auto frames = [&](const Tensor& source) { return window_frames(source, L, begin); };
  const auto moved = [&](const Tensor& poses) {
    Tensor out = frames(poses);
    for (int64_t t = 0; t < L; ++t)
      if (object.frame_valid.empty() || object.frame_valid[size_t(begin + t)]) {
        out.at(t, 0, 3) -= shift[0];
        out.at(t, 2, 3) -= shift[1];
      }
    return out;
  };
  w.poses = moved(object.poses);
  if (!object.given_poses.empty()) w.given_poses = moved(object.given_poses);
  if (!object.frame_valid.empty())
    w.frame_valid.assign(object.frame_valid.begin() + begin, object.frame_valid.begin() + begin + L);
  w.affordance = object.affordance;
  if (!object.contact_points.empty()) {
    w.contact_points = frames(object.contact_points);
    for (int64_t i = 0; i < w.contact_points.numel() / 3; ++i) {
      w.contact_points.data()[i * 3] -= shift[0];
      w.contact_points.data()[i * 3 + 2] -= shift[1];
    }
    w.contact_valid = frames(object.contact_valid);
  }
  return w;
}

// Moves one de-normalised person vector (235) by `shift` on the floor plane: its translation and Halpe keypoints.
void move_person(float* x, std::array<float, 2> shift) {
  x[features::kTranslBegin] += shift[0];
  x[features::kTranslBegin + 2] += shift[1];
  for (int k = 0; k < features::kHalpeKeypoints; ++k) {
    x[features::kHalpeBegin + 3 * k] += shift[0];
    x[features::kHalpeBegin + 3 * k + 2] += shift[1];
  }
}

// The same for every person vector of people (…, 235).
void move_people(Tensor& people, std::array<float, 2> shift) {
  for (int64_t r = 0; r < people.numel() / kFeatureDim; ++r) move_person(people.data() + r * kFeatureDim, shift);
}

// dst ← the cross-fade (1 − a)·dst + a·src of one de-normalised person vector (235): every joint's rotation by
// slerp (a linear mix of two 6D vectors far apart can pass near a degenerate one and flip the limb), the rest
// linearly.
void crossfade_person(float* dst, const float* src, float a) {
  for (int j = 0; j < features::kPoseJoints; ++j) {
    double d6[2][6], R[2][9];
    for (int i = 0; i < 6; ++i) {
      d6[0][i] = dst[6 * j + i];
      d6[1][i] = src[6 * j + i];
    }
    body::rot6d_to_matrix(d6[0], R[0]);
    body::rot6d_to_matrix(d6[1], R[1]);
    using Matrix = Eigen::Matrix<double, 3, 3, Eigen::RowMajor>;
    const Eigen::Quaterniond from{Matrix(Eigen::Map<const Matrix>(R[0]))}, to{Matrix(Eigen::Map<const Matrix>(R[1]))};
    const Matrix mixed = from.slerp(double(a), to).toRotationMatrix();
    double out[6];
    body::matrix_to_rot6d(mixed.data(), out);
    for (int i = 0; i < 6; ++i) dst[6 * j + i] = float(out[i]);
  }
  for (int i = features::kPoseDim; i < kFeatureDim; ++i) dst[i] = (1.f - a) * dst[i] + a * src[i];
}

// The contacts of a window starting at `start` over the `shared` frames it shares with the joined motion: the joined
// motion's (its people hold them), cross-faded to the window's own over the last of them (weights alpha from
// `held_frames`): a window's regressor may place a hand elsewhere, and a target that jumps where the people are held
// makes the guidance swing their arms. Joined points (T, 2, 2, 3) are world; the window's are moved by −shift.
void join_contacts(const Tensor& points, const Tensor& probability, int64_t start, int64_t shared, int64_t held_frames,
                   const std::vector<float>& alpha, std::array<float, 2> shift, const std::vector<uint8_t>& frame_valid,
                   Contacts& contacts, const LogFn& log) {
  const int64_t L = kWindowFrames;
  Tensor p = contacts.inputs.points.clone(), v = contacts.inputs.valid.clone();  // (L, 2, 2, 3), (L, 2, 2)
  // Which person is which is the regressor's choice per window: keep the joined motion's. Person 0 of this
  // window becomes person 1 when its contacts lie nearer the joined person 1's over the shared frames.
  double kept = 0, swapped = 0;
  for (int64_t t = 0; t < shared; ++t)
    for (int q = 0; q < 2; ++q)
      for (int h = 0; h < 2; ++h) {
        const float* joined = points.data() + (((start + t) * 2 + q) * 2 + h) * 3;
        const auto distance = [&](int r) {
          const float* own = p.data() + ((t * 2 + r) * 2 + h) * 3;
          const double dx = own[0] + shift[0] - joined[0], dy = own[1] - joined[1], dz = own[2] + shift[1] - joined[2];
          return std::sqrt(dx * dx + dy * dy + dz * dz) * double(probability.data()[((start + t) * 2 + q) * 2 + h]);
        };
        kept += distance(q);
        swapped += distance(1 - q);
      }
  if (swapped < kept) {
    for (int64_t t = 0; t < L; ++t) {
      std::swap_ranges(p.data() + t * 12, p.data() + t * 12 + 6, p.data() + t * 12 + 6);
      std::swap_ranges(v.data() + t * 4, v.data() + t * 4 + 2, v.data() + t * 4 + 2);
    }
    log("the contact model's two people swapped to match the previous window's");
  }
  for (int64_t t = 0; t < shared; ++t) {
    const float a = t < held_frames ? 0.f : alpha[size_t(t - held_frames)];
    for (int i = 0; i < 4; ++i) {
      const float* joined = points.data() + ((start + t) * 4 + i) * 3;
      float* own = p.data() + (t * 4 + i) * 3;
      own[0] = (1.f - a) * (joined[0] - shift[0]) + a * own[0];
      own[1] = (1.f - a) * joined[1] + a * own[1];
      own[2] = (1.f - a) * (joined[2] - shift[1]) + a * own[2];
      float& own_valid = v.data()[t * 4 + i];
      own_valid = (1.f - a) * probability.data()[(start + t) * 4 + i] + a * own_valid;
    }
  }
  contacts.inputs = features::make_contact_inputs(p, v, frame_valid);
}

// Where window w (de-normalised, world, (S, L, 2, 235)) puts each person and where the joined motion `out`
// (S, T, 2, 235) has them differ by an offset at the last shared frame: the window carries it from its held frames
// on, fading out over the rest of the window (a cosine), so that the cross-fade meets the joined motion where it
// ends and the window returns to its own placement slowly.
void carry_offset(const Tensor& out, int64_t start, int64_t shared, int64_t held_frames, Tensor& window) {
  const int64_t S = window.dim(0), L = window.dim(1), T = out.dim(1), F = kFeatureDim;
  if (shared >= L) return;
  const int64_t last = shared - 1, rest = L - shared;
  constexpr double kPi = 3.14159265358979323846;
  for (int64_t s = 0; s < S; ++s)
    for (int64_t p = 0; p < 2; ++p) {
      const float* joined = out.data() + ((s * T + start + last) * 2 + p) * F;
      const float* own = window.data() + ((s * L + last) * 2 + p) * F;
      const std::array<float, 2> offset{joined[features::kTranslBegin] - own[features::kTranslBegin],
                                        joined[features::kTranslBegin + 2] - own[features::kTranslBegin + 2]};
      for (int64_t f = held_frames; f < L; ++f) {
        const float fade = f <= last ? 1.f : float(0.5 * (1.0 + std::cos(kPi * double(f - last) / double(rest))));
        move_person(window.data() + ((s * L + f) * 2 + p) * F, {offset[0] * fade, offset[1] * fade});
      }
    }
}

}  // namespace

std::vector<float> blend_weights(int64_t blend) {
  std::vector<float> alpha(size_t(std::max<int64_t>(blend, 0)));
  constexpr double kPi = 3.14159265358979323846;
  for (int64_t i = 0; i < blend; ++i) alpha[size_t(i)] = float(0.5 * (1.0 - std::cos(kPi * double(i + 1) / double(blend + 1))));
  return alpha;
}

void generate_windows(const Models& models, const ObjectInput& object, const GenerateOptions& options,
                      const Request& request, const ProgressFn& progress, const LogFn& log, Generation& g) {
  const int64_t T = object.poses.dim(0), L = kWindowFrames, S = request.samples, F = kFeatureDim;
  const WindowPlan plan = plan_windows(T, options.window_overlap);
  const int64_t n = int64_t(plan.starts.size()), blend = plan.overlap - plan.held;
  log("trajectory: " + std::to_string(T) + " frames, generated whole as " + std::to_string(n) +
      " overlapping windows of 128 frames (overlap " + std::to_string(plan.overlap) + ": the first " +
      std::to_string(plan.held) + " held to the previous window while sampling, the last " + std::to_string(blend) +
      " cross-faded)");
  const LogFn quiet = [](const std::string&) {};
  // The first window's features, but not object_features' line about trimming: the whole trajectory is generated.
  const LogFn without_trajectory_line = [&](const std::string& line) {
    if (line.rfind("trajectory:", 0) != 0) log(line);
  };

  progress({"geometry", 0, 0, {}});
  const ObjectFeatures first = object_features(models, object, {}, options.mask_padded_frames, without_trajectory_line);
  // The object's surface samples and BPS do not depend on the frames: every window reuses the first one's.
  Overrides geometry;
  geometry.surface_points = first.points;
  geometry.surface_normals = first.normals;
  geometry.bps_contact = first.bps_contact;
  geometry.bps_motion = first.bps_motion;
  // Every window is generated where the first one starts: moved on the floor plane so that its first object
  // position is the trajectory's first (the networks were trained on windows that start near the origin, and the
  // normalisation statistics cover those positions), and moved back afterwards.
  const std::array<float, 2> origin = floor_position(object, 0, L);
  const Tensor& mean = models.velocity->global_mean();
  const Tensor& std = models.velocity->global_std();
  const std::vector<float> alpha = blend_weights(blend);

  // The joined motion (de-normalised, world), contacts and their probabilities over the whole trajectory.
  Tensor out({S, T, 2, F}), points({T, 2, 2, 3}), probability({T, 2, 2});
  sampling::SampleResult record;  // the stage results of every window, for the record
  SamplingSetup setup;
  for (int64_t w = 0; w < n; ++w) {
    const int64_t start = plan.starts[size_t(w)];
    const int64_t shared = w == 0 ? 0 : plan.starts[size_t(w - 1)] + L - start;  // frames shared with window w − 1
    const int64_t held_frames = shared - blend;                                     // ≥ plan.held
    const std::string tag = "window " + std::to_string(w + 1) + "/" + std::to_string(n) + " (frames " +
                            std::to_string(start) + "-" + std::to_string(start + L - 1) + ")";
    const LogFn window_log = [&](const std::string& line) { log(tag + ": " + line); };
    std::array<float, 2> shift{0.f, 0.f};
    ObjectFeatures later;
    Contacts contacts;
    if (w == 0) {
      progress({"contacts", 0, 0, {}});
      contacts = hand_contacts(models, object, first, {}, options.mask_padded_frames, log);
    } else {
      const std::array<float, 2> here = floor_position(object, start, L);
      shift = {here[0] - origin[0], here[1] - origin[1]};
      const ObjectInput moved = window_object(object, start, shift);
      later = object_features(models, moved, geometry, options.mask_padded_frames, quiet);
      contacts = hand_contacts(models, moved, later, {}, options.mask_padded_frames, quiet);
    }
    const ObjectFeatures& f = w == 0 ? first : later;
    if (w > 0)
      join_contacts(points, probability, start, shared, held_frames, alpha, shift,
                    options.mask_padded_frames ? f.window.valid : std::vector<uint8_t>{}, contacts, window_log);
    setup = setup_sampling(models, f, contacts, {}, request, options);
    if (w > 0) setup.x0 = sampling::make_noise(options.seed, S, L, uint64_t(w) << 32);

    // The joined motion's first frames of this window, moved into its frame and normalised, are held.
    sampling::HeldFrames held;
    if (w > 0) {
      held.weight.assign(size_t(L), 0.f);
      std::fill_n(held.weight.begin(), held_frames, 1.f);
      held.target = Tensor({S, L, 2, F});
      for (int64_t s = 0; s < S; ++s)
        std::copy_n(out.data() + (s * T + start) * 2 * F, held_frames * 2 * F, held.target.data() + s * L * 2 * F);
      move_people(held.target, {-shift[0], -shift[1]});
      features::normalise(held.target, mean, std);
    }
    const ProgressFn window_progress = [&](const Progress& p) {
      Progress q = p;
      if (q.stage == "sampling") {
        q.step = int(w) * setup.options.steps + p.step;
        q.steps = int(n) * setup.options.steps;
      }
      q.detail = "window " + std::to_string(w + 1) + "/" + std::to_string(n) + (p.detail.empty() ? "" : ", " + p.detail);
      progress(q);
    };
    sampling::SampleResult result = run_sampler(models, object.mesh, f, contacts, setup, options, window_progress,
                                                window_log, w > 0 ? &held : nullptr);

    // Into the joined motion: the held frames (which equal it, to rounding), then the rest of the shared frames
    // cross-faded from the previous window to this one, then this window's.
    Tensor window = std::move(result.out);
    move_people(window, shift);
    if (w > 0) carry_offset(out, start, shared, held_frames, window);
    for (int64_t s = 0; s < S; ++s)
      for (int64_t f = 0; f < L; ++f) {
        const float* src = window.data() + (s * L + f) * 2 * F;
        float* dst = out.data() + (s * T + start + f) * 2 * F;
        if (f < held_frames || f >= shared) {
          std::copy_n(src, 2 * F, dst);
          continue;
        }
        for (int64_t p = 0; p < 2; ++p) crossfade_person(dst + p * F, src + p * F, alpha[size_t(f - held_frames)]);
      }
    // Contacts: this window's (over the shared frames they are the joined ones cross-faded to its own).
    for (int64_t f = std::max<int64_t>(held_frames, 0); f < L; ++f) {
      for (int i = 0; i < 12; ++i) points.data()[(start + f) * 12 + i] = contacts.inputs.points.data()[f * 12 + i];
      for (int i = 0; i < 4; ++i) {
        points.data()[((start + f) * 4 + i) * 3] += shift[0];
        points.data()[((start + f) * 4 + i) * 3 + 2] += shift[1];
        probability.data()[(start + f) * 4 + i] = contacts.inputs.valid.data()[f * 4 + i];
      }
    }
    for (sampling::StageResult& stage : result.stages) record.stages.push_back(std::move(stage));
  }

  progress({"decoding", 0, 0, {}});
  g.real_frames = T;
  const features::ObjectWindow whole = features::object_window(object.poses, object.frame_valid, 0, T);
  assemble_generation(*models.body, out, whole.valid, whole.obj_pose, points, probability, g);
  g.meta = generation_record(models, request, setup, first, options, record);
  output::GenerationRecord& r = *g.meta.generation;
  r.window_starts = plan.starts;
  r.window_length = L;
  r.window_overlap = plan.overlap;
  r.window_held = plan.held;
  g.motion.meta_json = output::make_motion_meta(g.meta);
}

}  // namespace stacom::pipeline
