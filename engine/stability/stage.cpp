// engine/stability/stage.cpp — see stage.h.
#include "engine/stability/stage.h"

#include <omp.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <stdexcept>

#include "engine/body/rotations.h"
#include "engine/geometry/nearest_rotation.h"
#include "engine/stability/humanoid_spec.h"
#include "engine/stability/physical_check.h"

namespace stacom::stability {

namespace {

uint64_t mix(uint64_t x) {  // splitmix64's finaliser
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

bool finite_frame(const StagePerson& p, int64_t t) {
  for (const Eigen::Quaterniond& q : p.local[size_t(t)])
    if (!q.coeffs().allFinite() || q.norm() < 1e-6) return false;
  return p.transl[size_t(t)].allFinite();
}

void check_sample(const StageSample& sample, int64_t frames, int64_t s) {
  for (int p = 0; p < 2; ++p) {
    const StagePerson& person = sample[size_t(p)];
    const std::string who = "stability stage: sample " + std::to_string(s) + " person " + std::to_string(p);
    if (int64_t(person.local.size()) < frames || int64_t(person.transl.size()) < frames ||
        int64_t(person.contact_point.size()) < frames || int64_t(person.contact_valid.size()) < frames)
      throw std::invalid_argument(who + ": fewer frames than the stage runs on");
    for (int64_t t = 0; t < frames; ++t)
      if (person.local[size_t(t)].size() != size_t(body::kSmplxBodyJoints))
        throw std::invalid_argument(who + ": 22 joint rotations per frame are needed");
    if (person.betas.empty()) throw std::invalid_argument(who + ": no betas");
  }
}

}  // namespace

void object_pose_from_matrix(const float* m, Eigen::Vector3d& position, Eigen::Quaterniond& orientation) {
  double block[9], rotation[9];
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) block[r * 3 + c] = m[r * 4 + c];
  geometry::nearest_rotation(block, rotation);
  position = Eigen::Vector3d(m[3], m[7], m[11]);
  orientation = Eigen::Quaterniond(Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(rotation));
}

const char* preset_name(PhysicsPreset preset) { return preset == PhysicsPreset::Paper ? "paper" : "release"; }

PhysicsPreset parse_preset(const std::string& name) {
  if (name == "release") return PhysicsPreset::Release;
  if (name == "paper") return PhysicsPreset::Paper;
  throw std::invalid_argument("unknown physics preset '" + name + "' (choose release or paper)");
}

StageOptions stage_options_for(PhysicsPreset preset) {
  StageOptions o;
  o.preset = preset;
  physics::StabilitySearchOptions& s = o.search;
  // RELEASE_PHYSICS.md §2: lowerback/upperback/chest ±0.15, clavicles ±0.20, shoulders ±0.60, elbows ±0.50; the
  // root position ±0.15 m; legs, necks and the root rotation pinned.
  s.joints = {{3, 0.15}, {6, 0.15}, {9, 0.15}, {13, 0.20}, {14, 0.20}, {16, 0.60}, {17, 0.60}, {18, 0.50}, {19, 0.50}};
  s.root_bound = 0.15;
  s.sigma = 0.3;
  s.population = 12;
  s.generations = 20;
  s.fps = 30.0;
  s.control_steps = 8;
  if (preset == PhysicsPreset::Release) {
    s.cost = physics::StabilityCost::Release;
    s.lookahead_steps = 12;
    o.smoothing_sigma = 2.0;
  } else {
    s.cost = physics::StabilityCost::Paper;
    s.lookahead_steps = 0;
    o.smoothing_sigma = 0.0;
  }
  return o;
}

void set_cost_weight(physics::StabilityWeights& w, const std::string& name, double value) {
  const std::pair<const char*, double*> named[] = {{"wrist", &w.wrist},
                                                   {"wrist_shell", &w.wrist_shell},
                                                   {"penetration", &w.penetration},
                                                   {"drift", &w.drift},
                                                   {"body", &w.body},
                                                   {"object_rotation", &w.object_rotation},
                                                   {"object_position", &w.object_position},
                                                   {"force", &w.force},
                                                   {"torque", &w.torque},
                                                   {"energy", &w.energy},
                                                   {"energy_scale", &w.energy_scale}};
  std::string choices;
  for (const auto& [key, field] : named) {
    if (name == key) {
      if (!std::isfinite(value) || value < 0 || (name == "energy_scale" && !(value > 0)))
        throw std::invalid_argument("physics weight " + name + " must be a finite value >= 0 (energy_scale > 0)");
      *field = value;
      return;
    }
    choices += std::string(choices.empty() ? "" : ", ") + key;
  }
  throw std::invalid_argument("unknown physics weight '" + name + "' (choose " + choices + ")");
}

StageOptions stage_options_from(const PhysicsOptions& p) {
  StageOptions o = stage_options_for(p.preset == "auto" ? kDefaultPreset : parse_preset(p.preset));
  if (p.generations < 0 || p.population < 0 || p.frame_stride < 0 || p.threads < 0 || !(p.sigma >= 0))
    throw std::invalid_argument("physics: generations, population, stride, threads and sigma must not be negative");
  if (p.population == 1) throw std::invalid_argument("physics: the population must be at least 2");
  if (p.generations > 0) o.search.generations = p.generations;
  if (p.population > 0) o.search.population = p.population;
  if (p.sigma > 0) o.search.sigma = p.sigma;
  if (p.frame_stride > 0) o.frame_stride = p.frame_stride;
  if (p.smoothing_sigma >= 0) o.smoothing_sigma = p.smoothing_sigma;
  o.threads = p.threads;
  o.spread = p.spread;
  if (p.root == "residual") {
    o.search.residual_root = kResidualRootStiffness;
    o.search.residual_damping = kResidualRootDamping;
  } else if (p.root != "kinematic") {
    throw std::invalid_argument("physics root '" + p.root + "' (choose kinematic or residual)");
  }
  if (p.collision == "trimesh")
    o.trimesh = true;
  else if (p.collision != "hull")
    throw std::invalid_argument("physics collision '" + p.collision + "' (choose hull or trimesh)");
  if (p.write_back == "targets")
    o.write_back = WriteBack::Targets;
  else if (p.write_back != "simulated")
    throw std::invalid_argument("physics write-back '" + p.write_back + "' (choose simulated or targets)");
  for (const auto& [name, value] : p.weights) set_cost_weight(o.search.weights, name, value);
  return o;
}

std::string StageReport::summary() const {
  double before = 0, after = 0;
  int counted = 0;
  for (const StageFrame& f : frames)
    if (f.refined && std::isfinite(f.unrefined_cost)) before += f.unrefined_cost, after += f.best_cost, ++counted;
  char line[320];
  std::snprintf(line, sizeof line,
                "%zu frame(s) searched: %d refined, %d kept; %lld rollouts (%lld world steps) in %.2f s, %.0f "
                "rollouts/s; mean cost %.4g -> %.4g",
                frames.size(), refined, kept, static_cast<long long>(rollouts), static_cast<long long>(world_steps),
                seconds, seconds > 0 ? double(rollouts) / seconds : 0.0, counted ? before / counted : 0.0,
                counted ? after / counted : 0.0);
  return line;
}

StageReport run_stability_stage(const body::BodyModel& model, std::vector<StageSample>& samples,
                                const StageObject& object, int64_t frames, uint64_t seed, int64_t first_sample,
                                const StageOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  if (frames < 1) throw std::invalid_argument("stability stage: no frames");
  if (int64_t(object.position.size()) < frames || int64_t(object.orientation.size()) < frames)
    throw std::invalid_argument("stability stage: the object's trajectory is shorter than the motion");
  if (options.frame_stride < 1) throw std::invalid_argument("stability stage: the frame stride must be >= 1");
  for (size_t s = 0; s < samples.size(); ++s) check_sample(samples[s], frames, int64_t(s));

  StageReport report;
  // One humanoid per person, from its shape.
  std::vector<std::array<physics::HumanoidSpec, 2>> specs(samples.size());
  for (size_t s = 0; s < samples.size(); ++s)
    for (size_t p = 0; p < 2; ++p) {
      const StagePerson& person = samples[s][p];
      specs[s][p] = humanoid_spec(model, person.betas.data(), int(person.betas.size()));
    }
  // The frames: every stride-th of those with a valid contact (either person, either hand).
  struct Task {
    size_t sample;
    int frame;
  };
  std::vector<Task> tasks;
  for (size_t s = 0; s < samples.size(); ++s) {
    int listed = 0;
    for (int64_t t = 0; t < frames; ++t) {
      bool contact = false;
      for (const StagePerson& person : samples[s])
        for (float v : person.contact_valid[size_t(t)]) contact = contact || v > options.contact_threshold;
      if (contact && listed++ % options.frame_stride == 0) tasks.push_back({s, int(t)});
    }
  }
  physics::TrackedObject body = tracked_object(object.body);
  body.trimesh = options.trimesh;

  std::vector<physics::StabilityFrameResult> results(tasks.size());
  std::vector<std::string> errors(tasks.size());
  std::atomic<int> done{0};
  std::atomic<int64_t> rollouts{0};
  // ODE's trimesh collider keeps process-wide caches in a build without its thread-local storage (OU; Debian's has
  // none, physics/ode_runtime.h): trimesh worlds step one at a time (the results are the same bits either way).
  const int threads = options.trimesh ? 1 : options.threads > 0 ? options.threads : omp_get_max_threads();
#pragma omp parallel for schedule(dynamic, 1) num_threads(threads)
  for (size_t k = 0; k < tasks.size(); ++k) {
    const Task& task = tasks[k];
    const StageSample& sample = samples[task.sample];
    const int f = task.frame, before = f > 0 ? f - 1 : f, after = int(std::min<int64_t>(f + 1, frames - 1));
    try {
      std::array<physics::StabilityPerson, 2> people;
      for (size_t p = 0; p < 2; ++p) {
        const StagePerson& src = sample[p];
        if (!finite_frame(src, f) || !finite_frame(src, before))
          throw std::invalid_argument("a non-finite pose in the motion");
        physics::StabilityPerson& dst = people[p];
        const physics::HumanoidSpec& spec = specs[task.sample][p];
        dst.spec = &spec;
        // The root joint is where the body model puts the pelvis: J0(β) + transl.
        dst.start_local = src.local[size_t(before)];
        dst.target_local = src.local[size_t(f)];
        dst.start_root = spec.segments[0].joint + src.transl[size_t(before)];
        dst.target_root = spec.segments[0].joint + src.transl[size_t(f)];
        for (size_t h = 0; h < 2; ++h) {
          dst.wrist_segment[h] = src.slot_wrist[h];
          dst.contact_valid[h] = src.contact_valid[size_t(f)][h] > options.contact_threshold;
          dst.contact_point[h] = src.contact_point[size_t(f)][h];
        }
      }
      physics::TrackedObject obj = body;
      for (int t : {before, f, after}) {
        obj.position.push_back(object.position[size_t(t)]);
        obj.orientation.push_back(object.orientation[size_t(t)]);
      }
      physics::StabilitySearchOptions so = options.search;
      so.seed = mix(seed ^ mix(uint64_t(first_sample + int64_t(task.sample)) * 0x100000001B3ull + uint64_t(f)));
      results[k] = physics::optimise_frame(people, obj, so);
    } catch (const std::exception& e) {
      errors[k] = e.what();
    }
    rollouts += results[k].rollouts;
    const int now = ++done;
    if (options.progress) {
      const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      char rate[48];
      std::snprintf(rate, sizeof rate, "%.0f rollouts/s", seconds > 0 ? double(rollouts.load()) / seconds : 0.0);
#pragma omp critical(stability_progress)
      options.progress(now, int(tasks.size()), rate);
    }
  }

  // Write back after every search: each frame's search read the unrefined frames f−1 and f.
  struct Correction {  // what a refined frame's write-back changed: rotations left-multiplied, transl added
    int frame = 0;
    std::array<std::vector<Eigen::Quaterniond>, 2> rotation;  // per written joint (the root first)
    std::array<Eigen::Vector3d, 2> transl;
  };
  std::vector<int> written = {0};
  written.insert(written.end(), kWrittenBackJoints.begin(), kWrittenBackJoints.end());
  std::vector<std::vector<Correction>> corrections(samples.size());
  for (size_t k = 0; k < tasks.size(); ++k) {
    const Task& task = tasks[k];
    const physics::StabilityFrameResult& r = results[k];
    StageFrame frame;
    frame.sample = first_sample + int64_t(task.sample);
    frame.frame = task.frame;
    frame.refined = errors[k].empty() && r.refined;
    frame.unrefined_cost = r.unrefined_cost;
    frame.best_cost = r.best_cost;
    frame.rollouts = r.rollouts;
    frame.failed = r.failed;
    frame.failure = errors[k].empty() ? r.failure : errors[k];
    report.rollouts += r.rollouts;
    report.world_steps += r.world_steps;
    const std::string where = "sample " + std::to_string(frame.sample) + " frame " + std::to_string(task.frame);
    if (!frame.refined) {
      ++report.kept;
      report.warnings.push_back("physics: " + where + " keeps its unrefined pose (" + frame.failure + ")");
    } else {
      ++report.refined;
      if (r.failed > 0)
        report.warnings.push_back("physics: " + where + ": " + std::to_string(r.failed) + " of " +
                                  std::to_string(r.rollouts) + " rollouts blew up (" + r.failure + ")");
      StageSample& sample = samples[task.sample];
      Correction c;
      c.frame = task.frame;
      for (size_t p = 0; p < 2; ++p) {
        StagePerson& person = sample[p];
        std::vector<Eigen::Quaterniond>& local = person.local[size_t(task.frame)];
        const bool targets = options.write_back == WriteBack::Targets;
        const std::vector<Eigen::Quaterniond>& pose = targets ? r.target_local[p] : r.local[p];
        for (int j : written) {
          c.rotation[p].push_back((pose[size_t(j)] * local[size_t(j)].conjugate()).normalized());
          local[size_t(j)] = pose[size_t(j)];
        }
        const Eigen::Vector3d transl =
            (targets ? r.target_root[p] : r.root[p]) - specs[task.sample][p].segments[0].joint;
        c.transl[p] = transl - person.transl[size_t(task.frame)];
        person.transl[size_t(task.frame)] = transl;
      }
      corrections[task.sample].push_back(std::move(c));
    }
    report.frames.push_back(frame);
  }
  // Spread: the frames between two refined ones take the corrections interpolated (slerp, lerp); a frame within a
  // stride of one refined frame only takes its correction faded out linearly with the distance.
  if (options.spread)
    for (size_t s = 0; s < samples.size(); ++s) {
      const std::vector<Correction>& cs = corrections[s];
      size_t next = 0;
      for (int t = 0; t < int(frames); ++t) {
        while (next < cs.size() && cs[next].frame < t) ++next;
        if (next < cs.size() && cs[next].frame == t) continue;  // refined itself
        const Correction* before = next > 0 ? &cs[next - 1] : nullptr;
        const Correction* after = next < cs.size() ? &cs[next] : nullptr;
        const int reach = options.frame_stride;
        if (before && t - before->frame > reach) before = nullptr;
        if (after && after->frame - t > reach) after = nullptr;
        if (!before && !after) continue;
        // Weights of the two corrections (one of them faded towards identity when the other is missing).
        double wa = 0, wb = 0;
        if (before && after) {
          wb = double(after->frame - t) / double(after->frame - before->frame);
          wa = 1.0 - wb;
        } else if (before) {
          wb = 1.0 - double(t - before->frame) / double(reach + 1);
        } else {
          wa = 1.0 - double(after->frame - t) / double(reach + 1);
        }
        for (size_t p = 0; p < 2; ++p) {
          StagePerson& person = samples[s][p];
          for (size_t i = 0; i < written.size(); ++i) {
            const Eigen::Quaterniond I = Eigen::Quaterniond::Identity();
            const Eigen::Quaterniond qb = before ? before->rotation[p][i] : I, qa = after ? after->rotation[p][i] : I;
            // Blend the two corrections (normalised weights), then scale the blend by their total weight.
            const double total = wa + wb;
            const Eigen::Quaterniond blend = qb.slerp(total > 0 ? wa / total : 0.0, qa);
            const Eigen::Quaterniond corr = I.slerp(std::min(1.0, total), blend);
            Eigen::Quaterniond& q = person.local[size_t(t)][size_t(written[i])];
            q = (corr * q).normalized();
          }
          if (before) person.transl[size_t(t)] += wb * before->transl[p];
          if (after) person.transl[size_t(t)] += wa * after->transl[p];
        }
      }
    }
  report.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return report;
}

void gaussian_filter_1d(float* values, int64_t n, int64_t stride, double sigma) {
  if (!(sigma > 0) || n < 2) return;
  const int radius = int(4.0 * sigma + 0.5);
  std::vector<double> w(size_t(2 * radius + 1));
  double total = 0;
  for (int i = -radius; i <= radius; ++i) total += w[size_t(i + radius)] = std::exp(-0.5 * i * i / (sigma * sigma));
  for (double& x : w) x /= total;
  std::vector<double> in(static_cast<size_t>(n));
  for (int64_t t = 0; t < n; ++t) in[size_t(t)] = values[t * stride];
  // scipy's "reflect" (d c b a | a b c d | d c b a): index −1 is 0, index n is n − 1, periodic over 2n.
  const auto at = [&](int64_t i) {
    const int64_t period = 2 * n;
    i %= period;
    if (i < 0) i += period;
    return in[size_t(i < n ? i : period - 1 - i)];
  };
  for (int64_t t = 0; t < n; ++t) {
    double sum = 0;
    for (int i = -radius; i <= radius; ++i) sum += w[size_t(i + radius)] * at(t + i);
    values[t * stride] = float(sum);
  }
}

void smooth_joints(StageSample& sample, int64_t frames, double sigma) {
  if (!(sigma > 0) || frames < 2) return;
  for (StagePerson& person : sample)
    for (int j : kSmoothedJoints) {
      std::vector<float> d6(size_t(frames * 6));
      for (int64_t t = 0; t < frames; ++t) {
        const Eigen::Matrix<double, 3, 3, Eigen::RowMajor> R = person.local[size_t(t)][size_t(j)].toRotationMatrix();
        for (int k = 0; k < 6; ++k) d6[size_t(t * 6 + k)] = float(R.data()[k]);  // rows 1 and 2
      }
      for (int k = 0; k < 6; ++k) gaussian_filter_1d(d6.data() + k, frames, 6, sigma);
      for (int64_t t = 0; t < frames; ++t) {
        float R[9];
        body::rot6d_to_matrix(&d6[size_t(t * 6)], R);
        Eigen::Matrix3d M;
        for (int r = 0; r < 3; ++r)
          for (int c = 0; c < 3; ++c) M(r, c) = R[r * 3 + c];
        person.local[size_t(t)][size_t(j)] = Eigen::Quaterniond(M).normalized();
      }
    }
}

}  // namespace stacom::stability
