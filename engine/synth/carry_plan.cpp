// engine/synth/carry_plan.cpp — phases, path and trajectory of a carry (see carry_plan.h).
#include "engine/synth/carry_plan.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "engine/geometry/easing.h"

namespace stacom::synth {

namespace {

constexpr double kPi = 3.14159265358979323846;

// sin⁴(πu) on [0, 1], 0 outside: a bump whose value and first two derivatives vanish at both ends.
double bump(double u) {
  if (u <= 0 || u >= 1) return 0;
  const double s = std::sin(kPi * u);
  return s * s * s * s;
}

// Horizontal speed (m/s) at time t (s) into a carry of duration D: ramps up and down over a C² curve, with an
// optional stop around the middle.
double carry_speed(const CarryPlan& p, double t, double D) {
  if (p.peak_speed <= 0 || D <= 0) return 0;
  const double ramp = std::min(0.8, D / 3);
  double v = p.peak_speed * geometry::smootherstep(0, ramp, t) * geometry::smootherstep(0, ramp, D - t);
  if (p.stop_midway) {
    const double w = std::min(0.9, D / 4), x = std::fabs(t - D / 2);
    v *= geometry::smootherstep(w / 3, w, x);  // 0 within w/3 of the middle
  }
  return v;
}

struct PathSample {
  double x, z, heading;
};

// Position and heading of the object's centre at every frame (trapezoid integration of the speed).
std::vector<PathSample> integrate_path(const CarryPlan& p) {
  const double dt = 1.0 / kFps;
  const double D = double(p.lower_begin - p.lift_end) * dt;
  std::vector<double> speed(size_t(p.frames), 0.0), dist(size_t(p.frames), 0.0);
  for (int64_t f = 0; f < p.frames; ++f) speed[size_t(f)] = carry_speed(p, double(f - p.lift_end) * dt, D);
  for (int64_t f = 1; f < p.frames; ++f)
    dist[size_t(f)] = dist[size_t(f - 1)] + 0.5 * (speed[size_t(f)] + speed[size_t(f - 1)]) * dt;
  const double total = dist.back();
  std::vector<PathSample> path(size_t(p.frames));
  double x = p.start_x, z = p.start_z, prev_heading = p.heading;
  for (int64_t f = 0; f < p.frames; ++f) {
    double heading = p.heading;
    if (p.type == MotionType::CarryTurn && total > 0) heading += p.turn * dist[size_t(f)] / total;
    if (p.type == MotionType::Rotate)
      heading += p.turn * geometry::smootherstep(double(p.lift_end), double(p.lower_begin), double(f));
    if (f > 0) {  // advance along the mean heading of the step
      const double step = dist[size_t(f)] - dist[size_t(f - 1)], h = 0.5 * (heading + prev_heading);
      x += step * std::cos(h);
      z -= step * std::sin(h);
    }
    path[size_t(f)] = {x, z, heading};
    prev_heading = heading;
  }
  return path;
}

void require(bool ok, const std::string& what) {
  if (!ok) throw std::invalid_argument("carry plan: " + what);
}

}  // namespace

const char* motion_type_name(MotionType type) {
  switch (type) {
    case MotionType::Lift:
      return "lift";
    case MotionType::CarryStraight:
      return "carry-straight";
    case MotionType::CarryTurn:
      return "carry-turn";
    case MotionType::Rotate:
      return "rotate";
  }
  return "?";
}

const char* phase_name(Phase phase) {
  switch (phase) {
    case Phase::Approach:
      return "approach";
    case Phase::Grasp:
      return "grasp";
    case Phase::Lift:
      return "lift";
    case Phase::Carry:
      return "carry";
    case Phase::Lower:
      return "lower";
    case Phase::Release:
      return "release";
    case Phase::StepBack:
      return "step-back";
  }
  return "?";
}

CarryPlan random_plan(const SynthObject& object, MotionType type, int64_t frames, Rng& rng) {
  if (frames < 128) throw std::invalid_argument("carry plan: needs at least 128 frames, got " + std::to_string(frames));
  CarryPlan p;
  p.type = type;
  p.frames = frames;
  const auto frames_in = [&](int64_t lo, int64_t hi) { return lo + int64_t(rng.below(uint64_t(hi - lo + 1))); };
  p.grasp = frames_in(12, 20);
  p.lift_begin = p.grasp + 6;
  p.lift_end = p.lift_begin + frames_in(22, 30);
  const int64_t lower = frames_in(22, 30), release = 6, step_back = 16;
  p.lower_begin = frames - step_back - release - lower;
  p.lower_end = p.lower_begin + lower;
  p.release = p.lower_end + release;
  p.heading = rng.uniform(-kPi, kPi);
  // The centre's carry height: hands at about hip to chest height, never so low that the object touches the floor.
  // A long object held at its ends is carried at the hands' hanging height (the front person holds it behind them).
  p.carry_height = object.carried_at_ends ? rng.uniform(0.8, 0.88) - object.extent.y / 2 + 0.05
                                          : std::max(rng.uniform(0.75, 1.0), object.extent.y / 2 + 0.15);
  p.bob = rng.uniform(0.0, 0.06);
  const double max_tilt = object.carried_at_ends ? 0.06 : kMaxTilt;  // a long object's ends stay level
  p.tilt_pitch = rng.uniform(-max_tilt, max_tilt) * (rng.uniform() < 0.5 ? 1.0 : 0.3);
  p.tilt_roll = rng.uniform(-0.15, 0.15);
  switch (type) {
    case MotionType::Lift:
      break;
    case MotionType::CarryStraight:
      p.peak_speed = rng.uniform(0.5, 1.3);
      p.stop_midway = frames >= 200 && rng.uniform() < 0.4;
      break;
    case MotionType::CarryTurn:
      p.peak_speed = rng.uniform(0.5, 1.2);
      p.turn = rng.uniform(kPi / 4, kPi) * (rng.uniform() < 0.5 ? -1.0 : 1.0);
      p.stop_midway = frames >= 200 && rng.uniform() < 0.3;
      break;
    case MotionType::Rotate:
      p.turn = rng.uniform(kPi / 3, kPi) * (rng.uniform() < 0.5 ? -1.0 : 1.0);
      break;
  }
  // Speeding up and slowing down no harder than kMaxCarryAccel: a short carry is a slow one (the speed profile's
  // quintic ramps peak at 15/8 of peak_speed / ramp).
  {
    const double D = double(p.lower_begin - p.lift_end) / kFps, ramp = std::min(0.8, D / 3);
    double fastest = kMaxCarryAccel * ramp / 1.875;
    if (p.stop_midway) fastest = std::min(fastest, kMaxCarryAccel * (2 * std::min(0.9, D / 4) / 3) / 1.875);
    p.peak_speed = std::min(p.peak_speed, fastest);
    // The carry height's variation (1.5 periods over the carry) within half of that acceleration.
    p.bob = std::min(p.bob, 0.5 * kMaxCarryAccel * std::pow(D / (3 * kPi), 2));
  }
  // Turning no faster than two people can walk round it: the heading's peak rate at most kMaxTurnRate (a carry's
  // heading follows its distance, a rotation in place a quintic over the carry).
  const double D = double(p.lower_begin - p.lift_end) / kFps;
  if (type == MotionType::CarryTurn && p.peak_speed > 0) {
    double total = 0;
    for (int64_t f = p.lift_end; f < p.lower_begin; ++f)
      total += carry_speed(p, double(f - p.lift_end) / kFps, D) / kFps;
    const double most = kMaxTurnRate * total / p.peak_speed;
    p.turn = std::clamp(p.turn, -most, most);
  }
  if (type == MotionType::Rotate) {
    const double most = kMaxTurnRate * D / 1.875;  // the quintic's peak slope is 15/8
    p.turn = std::clamp(p.turn, -most, most);
  }
  check_plan(p, object);
  return p;
}

void check_plan(const CarryPlan& p, const SynthObject& object) {
  require(p.frames >= 2, "frames must be >= 2");
  require(0 < p.grasp && p.grasp <= p.lift_begin && p.lift_begin < p.lift_end && p.lift_end <= p.lower_begin &&
              p.lower_begin < p.lower_end && p.lower_end <= p.release && p.release < p.frames,
          "phases must increase: 0 < grasp <= lift_begin < lift_end <= lower_begin < lower_end <= release < frames");
  for (double v :
       {p.start_x, p.start_z, p.heading, p.carry_height, p.peak_speed, p.turn, p.tilt_pitch, p.tilt_roll, p.bob})
    require(std::isfinite(v), "a number is not finite");
  require(p.peak_speed >= 0 && p.peak_speed <= kMaxCarrySpeed, "peak_speed must be in [0, 1.5] m/s");
  require(std::fabs(p.tilt_pitch) <= kMaxTilt && std::fabs(p.tilt_roll) <= kMaxTilt, "tilts must be within 30 degrees");
  require(p.bob >= 0 && p.bob <= 0.2, "bob must be in [0, 0.2] m");
  require(p.carry_height - p.bob >= object.extent.y / 2 + 0.05, "the carry height leaves the object on the floor");
}

Phase phase_at(const CarryPlan& p, int64_t f) {
  if (f < p.grasp) return Phase::Approach;
  if (f < p.lift_begin) return Phase::Grasp;
  if (f < p.lift_end) return Phase::Lift;
  if (f < p.lower_begin) return Phase::Carry;
  if (f < p.lower_end) return Phase::Lower;
  if (f < p.release) return Phase::Release;
  return Phase::StepBack;
}

bool in_contact(const CarryPlan& p, int64_t f) { return f >= p.grasp && f < p.release; }

std::vector<double> plan_headings(const CarryPlan& p) {
  const std::vector<PathSample> path = integrate_path(p);
  std::vector<double> h(path.size());
  for (size_t i = 0; i < path.size(); ++i) h[i] = path[i].heading;
  return h;
}

Tensor plan_trajectory(const CarryPlan& p, const SynthObject& object) {
  check_plan(p, object);
  const std::vector<PathSample> path = integrate_path(p);
  const double rest = object.extent.y / 2;
  Tensor poses({p.frames, 4, 4});  // poses: (T, 4, 4) world-from-object
  for (int64_t f = 0; f < p.frames; ++f) {
    const double up = geometry::smootherstep(double(p.lift_begin), double(p.lift_end), double(f)) *
                      (1 - geometry::smootherstep(double(p.lower_begin), double(p.lower_end), double(f)));
    const double u = p.lower_begin > p.lift_end ? double(f - p.lift_end) / double(p.lower_begin - p.lift_end) : 0.0;
    const double held = bump(u);  // carry-phase variations, zero with two derivatives at its ends
    const double height = rest + up * (p.carry_height - rest) + p.bob * held * std::cos(3 * kPi * u);
    const double pitch = p.tilt_pitch * held, roll = p.tilt_roll * held;
    // R = R_y(heading) · R_z(pitch) · R_x(roll): tilts in the object's frame, then its yaw.
    const double cy = std::cos(path[size_t(f)].heading), sy = std::sin(path[size_t(f)].heading);
    const double cp = std::cos(pitch), sp = std::sin(pitch), cr = std::cos(roll), sr = std::sin(roll);
    const double rz[3][3] = {{cp, -sp, 0}, {sp, cp, 0}, {0, 0, 1}};
    const double rx[3][3] = {{1, 0, 0}, {0, cr, -sr}, {0, sr, cr}};
    const double ry[3][3] = {{cy, 0, sy}, {0, 1, 0}, {-sy, 0, cy}};
    double zx[3][3], r[3][3];
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) {
        zx[i][j] = 0;
        for (int k = 0; k < 3; ++k) zx[i][j] += rz[i][k] * rx[k][j];
      }
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) {
        r[i][j] = 0;
        for (int k = 0; k < 3; ++k) r[i][j] += ry[i][k] * zx[k][j];
      }
    float* m = poses.data() + f * 16;
    const double t[3] = {path[size_t(f)].x, height, path[size_t(f)].z};
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) m[i * 4 + j] = float(r[i][j]);
      m[i * 4 + 3] = float(t[i]);
    }
    m[12] = m[13] = m[14] = 0.f;
    m[15] = 1.f;
  }
  return poses;
}

}  // namespace stacom::synth
