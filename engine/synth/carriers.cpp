// engine/synth/carriers.cpp — arrangement, root path, gait and per-frame solve of the carriers (see carriers.h).
#include "engine/synth/carriers.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>

#include "engine/geometry/easing.h"

namespace stacom::synth {

namespace {

constexpr int kSwingFrames = 11;        // one step's swing, frames (0.37 s)
constexpr double kStepTrigger = 0.09;   // a planted foot steps when it lags its nominal place by this (m) ...
constexpr double kTurnTrigger = 0.3;    // ... or its yaw by this (rad)
constexpr double kStepHeight = 0.07;    // the swing's peak above the floor, m
constexpr double kApproachSpeed = 0.8;  // m/s, the mean speed of walking in to the object and stepping back
// Legs no straighter than this fraction of their length (a knee bent about 14°): near full extension the knee of a
// two-bone solve moves without bound as the ankle distance changes (a pop in the knee with every small step).
constexpr double kLegStretch = 0.97;
constexpr double kLargestShift = 0.3;  // m: the most the pelvis follows the hands (a given object's jump is not)
// The pelvis's least distance out from the object's end (its half length along the people's axis), m: the body's
// depth in front of the pelvis joint (more by a share of the knees' drop in a squat, when the knees come forward)
// and behind it (holding behind the back).
constexpr double kFrontDepth = 0.15, kKneeReach = 0.6, kBackDepth = 0.15;
// Walking with an object whose bottom is lower than the knees (a tall barrel), the pelvis also keeps the legs'
// strides clear of it.
constexpr double kKneeHeight = 0.6, kStrideReach = 0.15;
constexpr double kHipHeight = 0.95, kThighDepth = 0.08;
constexpr double kShiftSmoothing = 4.0;  // frames: σ of the smoothing of the pelvis's corrections
constexpr double kThinnestSide = 0.03;   // m: the least height of a side a palm can hold
constexpr double kMaxWalkSpeed = 2.0;    // m/s: the pelvis follows a faster jump of the object (a glitch) behind it
constexpr double kLowestPelvis = 0.5;    // m above the floor: a deep squat, leaning forward
constexpr double kLowestPelvisUpright = 0.45;  // a full squat with the back upright (holding behind the back)

Vec3 horizontal(const Vec3& v) { return {v.x, 0, v.z}; }

// World point and direction of an object-frame point / direction at frame f of (T, 4, 4) poses.
Vec3 to_world(const Tensor& poses, int64_t f, const Vec3& p) {
  const float* m = poses.data() + f * 16;
  return {m[0] * p.x + m[1] * p.y + m[2] * p.z + m[3], m[4] * p.x + m[5] * p.y + m[6] * p.z + m[7],
          m[8] * p.x + m[9] * p.y + m[10] * p.z + m[11]};
}
Vec3 rotate(const Tensor& poses, int64_t f, const Vec3& d) {
  const float* m = poses.data() + f * 16;
  return {m[0] * d.x + m[1] * d.y + m[2] * d.z, m[4] * d.x + m[5] * d.y + m[6] * d.z,
          m[8] * d.x + m[9] * d.y + m[10] * d.z};
}

double wrap_angle(double a) {
  constexpr double kPi = 3.14159265358979323846;
  while (a > kPi) a -= 2 * kPi;
  while (a < -kPi) a += 2 * kPi;
  return a;
}

}  // namespace

GraspPoint grasp_on_surface(const SynthObject& object, const geometry::MeshDistance& surface, const Vec3& near) {
  const geometry::MeshDistance::Closest on = surface.closest(near);
  Vec3 n = geometry::face_normal(object.mesh, on.face);
  if (geometry::dot(n, on.point) < 0) n = -1.0 * n;
  return {on.point, n};
}

Arrangement arrange_carriers(const SynthObject& object, const geometry::MeshDistance& surface, Rng& rng) {
  Arrangement a;
  const Vec3 e = object.extent;
  if (e.x < 0.2) {
    a.rejected = "the object is shorter than 0.2 m along its carrying axis: no room for two people";
    return a;
  }
  if (e.y < kThinnestSide) {
    char line[120];
    std::snprintf(line, sizeof line, "no graspable side: the object is %.3f m thick (a palm needs %.2f m of side)", e.y,
                  kThinnestSide);
    a.rejected = line;
    return a;
  }
  for (int p = 0; p < 2; ++p) {
    Carrier& c = a.people[size_t(p)];
    c.end = p == 0 ? 1.0 : -1.0;
    // A box is held from both ends facing each other (the one in front walks backward); a long object at its ends
    // with both facing the way they walk (the one in front holds it behind them, as a stretcher is carried).
    c.faces_object = !(object.carried_at_ends && c.end > 0);
    c.hands_hang = object.carried_at_ends;
    c.half_length = e.x / 2;
    c.half_height = e.y / 2;
    const double forward_x = c.faces_object ? -c.end : c.end;  // the person's forward along the object's x
    const double left_z = -forward_x;                          // up × forward
    const bool end_face = e.z > 0.6;  // too wide to hold both sides: hold the end face near its corners
    // How far in from its end a person's hands hold: near the corners of a box; on a cylinder well round its
    // sides, so that the forearms lie along the surface instead of pushing into it.
    const double inset = object.kind == ObjectKind::Cylinder ? 0.15 * e.x * rng.uniform(0.9, 1.1)
                         : object.carried_at_ends            ? rng.uniform(0.04, 0.1)
                                                             : std::clamp(0.12 * e.x, 0.05, 0.2);
    const double drop = std::min(0.07, 0.3 * e.y) * rng.uniform(0.6, 1.0);
    for (int h = 0; h < 2; ++h) {
      const double lateral = h == 0 ? left_z : -left_z;  // left hand on the person's left
      // Below the top edge; closer to it where the side is thin (a table's top), until the surface there is a side.
      GraspPoint on;
      for (double d : {drop, drop / 2, drop / 4, 0.008}) {
        const Vec3 candidate = end_face ? Vec3{c.end * e.x / 2, e.y / 2 - d, lateral * std::min(0.25, e.z / 2 - 0.06)}
                                        : Vec3{c.end * (e.x / 2 - inset), e.y / 2 - d, lateral * e.z / 2};
        on = grasp_on_surface(object, surface, candidate);
        if (std::fabs(on.normal.y) <= 0.6) break;
      }
      if (std::fabs(on.normal.y) > 0.6) {
        a.rejected = "no graspable side: the surface near the " + std::string(h == 0 ? "left" : "right") +
                     " hand of the person at the " + (c.end > 0 ? "+x" : "-x") + " end faces up or down";
        return a;
      }
      c.hands[size_t(h)] = on;
    }
    const double span = geometry::norm(c.hands[0].point - c.hands[1].point);
    if (span < 0.12 || span > 0.95) {
      char line[120];
      std::snprintf(line, sizeof line, "hand span out of range: %.3f m between the hands (holdable: 0.12 to 0.95 m)",
                    span);
      a.rejected = line;
      return a;
    }
    c.standoff = c.faces_object ? rng.uniform(0.26, 0.32) : rng.uniform(0.12, 0.18);
    c.approach = c.faces_object ? rng.uniform(0.5, 0.9) : rng.uniform(0.2, 0.35);
  }
  return a;
}

ContactSchedule plan_schedule(const CarryPlan& plan) {
  ContactSchedule s(static_cast<size_t>(plan.frames));
  for (int64_t f = 0; f < plan.frames; ++f) s[size_t(f)] = {uint8_t(in_contact(plan, f)), uint8_t(in_contact(plan, f))};
  return s;
}

namespace {

// Per frame and hand, 1 while the hand holds the object, rising over the `before` frames before a hold and falling
// over the `after` frames after it (quintic ramps).
std::vector<std::array<double, 2>> hold_weights(const ContactSchedule& schedule, int before, int after) {
  const int64_t T = int64_t(schedule.size());
  std::vector<std::array<double, 2>> r(static_cast<size_t>(T), {0.0, 0.0});
  for (int h = 0; h < 2; ++h) {
    int64_t last = -1000;  // the last holding frame so far
    for (int64_t f = 0; f < T; ++f) {
      if (schedule[size_t(f)][size_t(h)]) last = f;
      r[size_t(f)][size_t(h)] = 1 - geometry::smootherstep(1, 1 + after, double(f - last));
    }
    int64_t next = T + 1000;  // the next holding frame
    for (int64_t f = T - 1; f >= 0; --f) {
      if (schedule[size_t(f)][size_t(h)]) next = f;
      r[size_t(f)][size_t(h)] =
          std::max(r[size_t(f)][size_t(h)], 1 - geometry::smootherstep(0, before, double(next - f)));
    }
  }
  return r;
}

// Solves the body; while an arm falls short of its grasp, moves the pelvis by 1.1 × the wrists' mean shortfall,
// then `keep_out` (never lower than a squat, never into the object), and solves again, up to four times.
// t.pelvis ends where it was moved.
template <class KeepOut>
BodySolve follow_hands(const Skeleton& s, BodyTargets& t, const KeepOut& keep_out) {
  BodySolve b = solve_body(s, t);
  for (int iteration = 0; iteration < 4; ++iteration) {
    const Vec3 miss = 0.5 * (b.hand_shortfall[0] + b.hand_shortfall[1]);
    if (geometry::norm(miss) < 1e-4) break;
    const Vec3 before = t.pelvis;
    t.pelvis = t.pelvis + 1.1 * miss;
    keep_out(t.pelvis);
    if (geometry::norm(t.pelvis - before) < 1e-5) break;  // held back: it can go no nearer
    b = solve_body(s, t);
  }
  return b;
}

// A Gaussian moving average of σ frames over a path (the window shrinks and renormalises at the ends).
std::vector<Vec3> gaussian_smooth(const std::vector<Vec3>& path, double sigma) {
  const int64_t n = int64_t(path.size()), radius = int64_t(std::ceil(3 * sigma));
  std::vector<Vec3> out(path.size());
  for (int64_t i = 0; i < n; ++i) {
    Vec3 sum{0, 0, 0};
    double weight = 0;
    for (int64_t k = std::max<int64_t>(0, i - radius); k <= std::min(n - 1, i + radius); ++k) {
      const double w = std::exp(-double((k - i) * (k - i)) / (2 * sigma * sigma));
      sum = sum + w * path[size_t(k)];
      weight += w;
    }
    out[size_t(i)] = (1.0 / weight) * sum;
  }
  return out;
}

// gaussian_smooth of the path after taking, at each frame, the largest vector (by length) within 2σ: the result
// covers a peak instead of shaving it.
std::vector<Vec3> widened_smooth(const std::vector<Vec3>& path, double sigma) {
  const int64_t n = int64_t(path.size()), spread = int64_t(std::ceil(2 * sigma));
  std::vector<Vec3> widest(path.size());
  for (int64_t f = 0; f < n; ++f)
    for (int64_t k = std::max<int64_t>(0, f - spread); k <= std::min(n - 1, f + spread); ++k)
      if (geometry::norm(path[size_t(k)]) > geometry::norm(widest[size_t(f)])) widest[size_t(f)] = path[size_t(k)];
  return gaussian_smooth(widest, sigma);
}

}  // namespace

CarrierMotion carrier_motion(const Skeleton& s, const Carrier& c, const ContactSchedule& schedule,
                             const Tensor& poses) {
  const int64_t T = int64_t(schedule.size());
  if (poses.dim(0) != T) throw std::invalid_argument("carrier_motion: the schedule and the poses differ in frames");
  CarrierMotion out;
  // The hands reach out over 10 frames before a hold and let go over 10; the body crouches to a low grasp over a
  // longer 18 and rises over 16, so that knees and spine move no faster than people's do.
  const std::vector<std::array<double, 2>> hand_reach = hold_weights(schedule, 10, 10);
  const std::vector<std::array<double, 2>> crouch_weight = hold_weights(schedule, 18, 16);
  // The walk in before the first hold and back after the last: no faster than an unhurried 0.8 m/s on average.
  const auto walk = [&](int64_t frames) {
    return std::min(c.approach, kApproachSpeed * double(std::max<int64_t>(frames, 0)) / kFps);
  };
  int64_t first_hold = T, last_hold = -1;
  for (int64_t f = 0; f < T; ++f)
    if (schedule[size_t(f)][0] || schedule[size_t(f)][1]) first_hold = std::min(first_hold, f), last_hold = f;
  const double come_in = walk(first_hold - 3), go_back = walk(T - 1 - (last_hold + 3));
  const double pelvis_standing = s.rest[joint::kPelvis].y - s.sole_y;
  const double shoulder_standing = 0.5 * (s.rest[joint::kLeftShoulder].y + s.rest[joint::kRightShoulder].y) - s.sole_y;
  const double torso =
      0.5 * (s.rest[joint::kLeftShoulder].y + s.rest[joint::kRightShoulder].y) - s.rest[joint::kPelvis].y;
  const double ankle_height = 0.5 * (s.rest[joint::kLeftAnkle].y + s.rest[joint::kRightAnkle].y) - s.sole_y;
  const double foot_lateral = s.hip_width / 2 + 0.03;

  // 1. Per frame: grasp points, facing, reach, lean and the pelvis's desired place.
  std::vector<Vec3> pelvis(static_cast<size_t>(T));
  std::vector<double> yaw(static_cast<size_t>(T)), lean(static_cast<size_t>(T)), reach(static_cast<size_t>(T));
  std::vector<BodyTargets> targets(static_cast<size_t>(T));
  std::vector<Vec3> centre_at(static_cast<size_t>(T)), outward_at(static_cast<size_t>(T));  // horizontal
  std::vector<double> nearest(static_cast<size_t>(T));  // the pelvis's least distance out from the centre
  out.grasp_world.resize(static_cast<size_t>(T));
  out.contact.resize(static_cast<size_t>(T));
  for (int64_t f = 0; f < T; ++f) {
    BodyTargets& t = targets[size_t(f)];
    const Vec3 outward = normalized(horizontal(rotate(poses, f, {c.end, 0, 0})));
    const Vec3 forward = c.faces_object ? -1.0 * outward : outward;
    yaw[size_t(f)] = std::atan2(forward.x, forward.z);
    Vec3 mid{0, 0, 0};
    for (int h = 0; h < 2; ++h) {
      t.palm_point[size_t(h)] = to_world(poses, f, c.hands[size_t(h)].point);
      t.palm_normal[size_t(h)] = rotate(poses, f, c.hands[size_t(h)].normal);
      out.grasp_world[size_t(f)][size_t(h)] = t.palm_point[size_t(h)];
      mid = mid + 0.5 * t.palm_point[size_t(h)];
      out.contact[size_t(f)][size_t(h)] = schedule[size_t(f)][size_t(h)] ? 1 : 0;
    }
    const double r = std::max(hand_reach[size_t(f)][0], hand_reach[size_t(f)][1]);
    reach[size_t(f)] = r;
    // Hands below a comfortable reach (picking the object up from the floor): bend the knees (up to a squat),
    // and the spine for what the knees leave and a little more, as people do.
    // (Carried at hanging height, comfortable down to about the arms' length below the shoulders.)
    const double comfortable = c.hands_hang ? 0.9 * (s.upper_arm[0] + s.forearm[0]) : 0.42;
    const double excess = std::max(0.0, shoulder_standing - mid.y - comfortable);
    const double crouch = std::max(crouch_weight[size_t(f)][0], crouch_weight[size_t(f)][1]);
    // Facing away (holding it behind), only the knees can lower the hands: a deeper squat with the back upright.
    const double knees_full = c.faces_object ? std::min(0.32, 0.55 * excess) : std::min(0.6, excess);
    const double rest_drop = std::clamp((excess - knees_full) / torso, 0.0, 1.0);
    const double knees = crouch * knees_full;
    // The lean that drops the shoulders by rest_drop × torso is acos(1 − rest_drop), whose slope is infinite at 0 (a
    // pop as an object rises clear); (π/2)·x·(2 − x) has its ends and is smooth (the arms take the difference).
    const double bow = 1.5707963267948966 * rest_drop * (2 - rest_drop);
    lean[size_t(f)] = c.faces_object ? crouch * std::clamp(bow + 0.4 * excess, 0.0, 1.3) : 0.0;
    const double away = last_hold < 0
                            ? c.approach
                            : come_in * (1 - geometry::smootherstep(0, double(first_hold - 3), double(f))) +
                                  go_back * geometry::smootherstep(double(last_hold + 3), double(T - 1), double(f));
    // Reaching low, the shoulders come over the hands; the lean carries them forward of the pelvis.
    const double shoulders_ahead = c.standoff - 0.15 * crouch * std::min(1.0, excess / 0.5);
    const double standoff = shoulders_ahead + 0.85 * torso * std::sin(lean[size_t(f)]) + away;
    pelvis[size_t(f)] = horizontal(mid) + standoff * outward;
    centre_at[size_t(f)] = horizontal(to_world(poses, f, {0, 0, 0}));
    outward_at[size_t(f)] = outward;
    // Walking (the object moving) with an object lower than the knees, the legs' strides need room too.
    const double bottom = to_world(poses, f, {0, 0, 0}).y - c.half_height;
    const Vec3 ahead = to_world(poses, std::min(f + 1, T - 1), {0, 0, 0}),
               behind = to_world(poses, std::max<int64_t>(f - 1, 0), {0, 0, 0});
    const double speed = geometry::norm(horizontal(ahead - behind)) * kFps / 2;
    const double striding =
        geometry::smoothstep(0.05, 0.3, speed) * geometry::smoothstep(kKneeHeight, kKneeHeight - 0.15, bottom);
    // Below the hips, the object also clears the thighs and the knees ahead of them (the knees stay a little bent).
    const double thighs = geometry::smoothstep(kHipHeight, kHipHeight - 0.2, bottom);
    nearest[size_t(f)] = c.half_length +
                         (c.faces_object ? kFrontDepth + kKneeReach * knees + kThighDepth * thighs : kBackDepth) +
                         kStrideReach * striding;
    pelvis[size_t(f)].y = pelvis_standing - 0.01 - knees;
    t.look_at = c.faces_object ? to_world(poses, f, {0, 0, 0}) : pelvis[size_t(f)] + 3.0 * forward + Vec3{0, 0.3, 0};
  }

  // The pelvis's horizontal path no faster than a person walks (catalogue plans stay below; a given trajectory's
  // jump is followed over several frames, the hands reaching after it in step 4).
  for (int64_t f = 1; f < T; ++f) {
    const Vec3 step = horizontal(pelvis[size_t(f)] - pelvis[size_t(f - 1)]);
    const double length = geometry::norm(step), most = kMaxWalkSpeed / kFps;
    if (length > most) {
      const Vec3 limited = pelvis[size_t(f - 1)] + (most / length) * step;
      pelvis[size_t(f)].x = limited.x;
      pelvis[size_t(f)].z = limited.z;
    }
  }

  // Where the pelvis may go: no lower than a squat, and out from the object's end by the body's depth along the
  // person's axis (so that no correction below pulls the body into the object).
  const double lowest = c.faces_object ? kLowestPelvis : kLowestPelvisUpright;
  const auto keep_out = [&](Vec3& p, int64_t f) {
    p.y = std::max(p.y, lowest);
    const double out = geometry::dot(horizontal(p) - centre_at[size_t(f)], outward_at[size_t(f)]);
    if (out < nearest[size_t(f)]) p = p + (nearest[size_t(f)] - out) * outward_at[size_t(f)];
  };
  // 1b. Where the arms cannot reach from there, the pelvis follows the hands (the root's part of the IK): per frame
  // with the feet under it, then smoothed over time so that the root does not pop where a correction starts or
  // ends; the footsteps below follow the corrected path, and step 4 takes up what the smoothing left.
  {
    std::vector<Vec3> shift(static_cast<size_t>(T));
    for (int64_t f = 0; f < T; ++f) {
      if (reach[size_t(f)] <= 0) continue;
      BodyTargets t = targets[size_t(f)];
      t.pelvis = pelvis[size_t(f)];
      t.yaw = yaw[size_t(f)];
      t.lean = lean[size_t(f)];
      const Vec3 left{std::cos(t.yaw), 0, -std::sin(t.yaw)};
      for (int h = 0; h < 2; ++h) {
        t.grasp[size_t(h)] = hand_reach[size_t(f)][size_t(h)] > 0;
        t.reach[size_t(h)] = hand_reach[size_t(f)][size_t(h)];
        t.ankle[size_t(h)] =
            horizontal(t.pelvis) + (h == 0 ? foot_lateral : -foot_lateral) * left + Vec3{0, ankle_height, 0};
        t.foot_yaw[size_t(h)] = t.yaw;
      }
      follow_hands(s, t, [&](Vec3& p) { keep_out(p, f); });
      shift[size_t(f)] = t.pelvis - pelvis[size_t(f)];
    }
    const std::vector<Vec3> smooth = widened_smooth(shift, kShiftSmoothing);
    for (int64_t f = 0; f < T; ++f) {
      Vec3 moved = smooth[size_t(f)];
      if (geometry::norm(moved) > kLargestShift) moved = (kLargestShift / geometry::norm(moved)) * moved;
      pelvis[size_t(f)] = pelvis[size_t(f)] + moved;
    }
  }
  // 1c. Out of the object, smoothly: how far each frame's pelvis is inside its keep-out distance, widened and
  // smoothed the same way (a clamp per frame would kink the path), with 5 % to spare.
  {
    std::vector<Vec3> push(static_cast<size_t>(T));
    for (int64_t f = 0; f < T; ++f) {
      const double out = geometry::dot(horizontal(pelvis[size_t(f)]) - centre_at[size_t(f)], outward_at[size_t(f)]);
      if (out < nearest[size_t(f)]) push[size_t(f)] = (nearest[size_t(f)] - out) * outward_at[size_t(f)];
    }
    const std::vector<Vec3> smooth = widened_smooth(push, kShiftSmoothing);
    for (int64_t f = 0; f < T; ++f) {
      pelvis[size_t(f)] = pelvis[size_t(f)] + 1.05 * smooth[size_t(f)];
      pelvis[size_t(f)].y = std::max(pelvis[size_t(f)].y, lowest);
    }
  }

  // 2. Footsteps: planted until the pelvis has moved or turned away from the footprint, then one swing.
  const auto nominal = [&](int side, int64_t f) {
    f = std::clamp<int64_t>(f, 0, T - 1);
    const double yw = yaw[size_t(f)];
    const Vec3 left{std::cos(yw), 0, -std::sin(yw)};
    return horizontal(pelvis[size_t(f)]) + (side == 0 ? foot_lateral : -foot_lateral) * left;
  };
  struct Foot {
    Vec3 at;
    double yaw = 0;
    int64_t swing_begin = -1;  // swinging on [swing_begin, swing_begin + kSwingFrames)
    Vec3 from, to;
    double from_yaw = 0, to_yaw = 0;
  };
  std::array<Foot, 2> feet;
  for (int side = 0; side < 2; ++side) {
    feet[size_t(side)].at = nominal(side, 0);
    feet[size_t(side)].yaw = yaw[0];
  }
  std::vector<std::array<Vec3, 2>> foot_pos(static_cast<size_t>(T));
  std::vector<std::array<double, 2>> foot_yaw(static_cast<size_t>(T)), lift(static_cast<size_t>(T));
  out.planted.resize(static_cast<size_t>(T));
  for (int64_t f = 0; f < T; ++f) {
    const auto swinging = [&](const Foot& ft) { return ft.swing_begin >= 0 && f < ft.swing_begin + kSwingFrames; };
    if (!swinging(feet[0]) && !swinging(feet[1])) {
      int best = -1;
      double worst = 0;
      for (int side = 0; side < 2; ++side) {
        const double lag = geometry::norm(nominal(side, f + kSwingFrames) - feet[size_t(side)].at) / kStepTrigger;
        const double turn =
            std::fabs(wrap_angle(yaw[size_t(std::min(f + kSwingFrames, T - 1))] - feet[size_t(side)].yaw)) /
            kTurnTrigger;
        const double need = std::max(lag, turn);
        if (need > 1 && need > worst) worst = need, best = side;
      }
      if (best >= 0 && f + 2 < T) {
        Foot& ft = feet[size_t(best)];
        const int64_t land = f + kSwingFrames + kSwingFrames / 2;  // aim where the pelvis will be, a little ahead
        ft.swing_begin = f;
        ft.from = ft.at;
        ft.to = nominal(best, land);
        ft.from_yaw = ft.yaw;
        ft.to_yaw = ft.yaw + wrap_angle(yaw[size_t(std::min(land, T - 1))] - ft.yaw);
      }
    }
    for (int side = 0; side < 2; ++side) {
      Foot& ft = feet[size_t(side)];
      double up = 0;
      if (swinging(ft)) {
        const double u = double(f - ft.swing_begin + 1) / kSwingFrames;
        const double w = geometry::smootherstep(0, 1, u);
        ft.at = (1 - w) * ft.from + w * ft.to;
        ft.yaw = (1 - w) * ft.from_yaw + w * ft.to_yaw;
        up = u < 1 ? kStepHeight * std::sin(3.14159265358979323846 * u) : 0.0;
      }
      foot_pos[size_t(f)][size_t(side)] = ft.at;
      foot_yaw[size_t(f)][size_t(side)] = ft.yaw;
      lift[size_t(f)][size_t(side)] = up;
      out.planted[size_t(f)][size_t(side)] = swinging(ft) && up > 0 ? 0 : 1;
    }
  }

  // 3. The pelvis no higher than both legs reach (walking lowers it between footprints).
  for (int64_t f = 0; f < T; ++f) {
    const Mat3 turn = Mat3::axis_angle({0, 1, 0}, yaw[size_t(f)]);
    double highest = pelvis[size_t(f)].y;
    for (int side = 0; side < 2; ++side) {
      const int hip = side == 0 ? joint::kLeftHip : joint::kRightHip;
      const Vec3 hip_offset = turn * (s.rest[size_t(hip)] - s.rest[joint::kPelvis]);
      const Vec3 hip_h = horizontal(pelvis[size_t(f)] + hip_offset);
      const double reach_leg = kLegStretch * (s.thigh[size_t(side)] + s.shin[size_t(side)]);
      const double dh = std::min(geometry::norm(hip_h - foot_pos[size_t(f)][size_t(side)]), 0.99 * reach_leg);
      const double ankle_y = ankle_height + lift[size_t(f)][size_t(side)];
      highest = std::min(highest, ankle_y + std::sqrt(reach_leg * reach_leg - dh * dh) - hip_offset.y);
    }
    pelvis[size_t(f)].y = highest;
  }

  // 4. The whole-body solve per frame.
  out.local.resize(static_cast<size_t>(T));
  out.transl.resize(static_cast<size_t>(T));
  for (int64_t f = 0; f < T; ++f) {
    BodyTargets& t = targets[size_t(f)];
    t.pelvis = pelvis[size_t(f)];
    t.yaw = yaw[size_t(f)];
    t.lean = lean[size_t(f)];
    for (int h = 0; h < 2; ++h) {
      t.grasp[size_t(h)] = hand_reach[size_t(f)][size_t(h)] > 0;
      t.reach[size_t(h)] = hand_reach[size_t(f)][size_t(h)];
      t.ankle[size_t(h)] = foot_pos[size_t(f)][size_t(h)] + Vec3{0, ankle_height + lift[size_t(f)][size_t(h)], 0};
      t.foot_yaw[size_t(h)] = foot_yaw[size_t(f)][size_t(h)];
    }
    // What the smoothed shift of 1b left short is taken up where a hand holds the object (elsewhere it only reaches).
    const bool holding = schedule[size_t(f)][0] || schedule[size_t(f)][1];
    BodySolve b = holding ? follow_hands(s, t, [&](Vec3& p) { keep_out(p, f); }) : solve_body(s, t);
    for (int h = 0; h < 2; ++h)
      if (schedule[size_t(f)][size_t(h)]) out.worst_hand_gap = std::max(out.worst_hand_gap, b.hand_gap[size_t(h)]);
    out.local[size_t(f)] = std::move(b.local);
    out.transl[size_t(f)] = b.transl;
  }
  return out;
}

}  // namespace stacom::synth
