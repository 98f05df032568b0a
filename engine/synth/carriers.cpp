// engine/synth/carriers.cpp — arrangement, root path, gait and per-frame solve of the carriers (see carriers.h).
#include "engine/synth/carriers.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>

#include "engine/geometry/easing.h"

namespace stacom::synth {

namespace {

constexpr int kSwingFrames = 11;       // one step's swing, frames (0.37 s)
constexpr double kStepTrigger = 0.09;  // a planted foot steps when it lags its nominal place by this (m) ...
constexpr double kTurnTrigger = 0.3;   // ... or its yaw by this (rad)
constexpr double kStepHeight = 0.07;   // the swing's peak above the floor, m
constexpr double kThinnestSide = 0.03;  // m: the least height of a side a palm can hold
constexpr double kMaxWalkSpeed = 2.0;  // m/s: the pelvis follows a faster jump of the object (a glitch) behind it
constexpr double kLowestPelvis = 0.5;          // m above the floor: a deep squat, leaning forward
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
  const auto& f = object.mesh.faces[size_t(on.face)];
  const Vec3 v0 = object.mesh.vertices[size_t(f[0])], v1 = object.mesh.vertices[size_t(f[1])],
             v2 = object.mesh.vertices[size_t(f[2])];
  Vec3 n = normalized(geometry::cross(v1 - v0, v2 - v0));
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

// Per frame and hand, how far the hand has reached out to its grasp point: 1 while holding, rising over the 10
// frames before a hold and falling over the 8 after it.
std::vector<std::array<double, 2>> reach_weights(const ContactSchedule& schedule) {
  const int64_t T = int64_t(schedule.size());
  std::vector<std::array<double, 2>> r(static_cast<size_t>(T), {0.0, 0.0});
  for (int h = 0; h < 2; ++h) {
    int64_t last = -1000;  // the last holding frame so far
    for (int64_t f = 0; f < T; ++f) {
      if (schedule[size_t(f)][size_t(h)]) last = f;
      r[size_t(f)][size_t(h)] = 1 - geometry::smootherstep(1, 9, double(f - last));
    }
    int64_t next = T + 1000;  // the next holding frame
    for (int64_t f = T - 1; f >= 0; --f) {
      if (schedule[size_t(f)][size_t(h)]) next = f;
      r[size_t(f)][size_t(h)] = std::max(r[size_t(f)][size_t(h)], 1 - geometry::smootherstep(0, 10, double(next - f)));
    }
  }
  return r;
}

}  // namespace

CarrierMotion carrier_motion(const Skeleton& s, const Carrier& c, const ContactSchedule& schedule,
                             const Tensor& poses) {
  const int64_t T = int64_t(schedule.size());
  if (poses.dim(0) != T) throw std::invalid_argument("carrier_motion: the schedule and the poses differ in frames");
  CarrierMotion out;
  const std::vector<std::array<double, 2>> hand_reach = reach_weights(schedule);
  int64_t first_hold = T, last_hold = -1;
  for (int64_t f = 0; f < T; ++f)
    if (schedule[size_t(f)][0] || schedule[size_t(f)][1]) first_hold = std::min(first_hold, f), last_hold = f;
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
    const double excess = std::max(0.0, shoulder_standing - mid.y - comfortable) * r;
    // Facing away (holding it behind), only the knees can lower the hands: a deeper squat with the back upright.
    const double knees = c.faces_object ? std::min(0.32, 0.55 * excess) : std::min(0.6, excess);
    const double rest_drop = std::clamp((excess - knees) / torso, 0.0, 1.0);
    lean[size_t(f)] = c.faces_object ? std::clamp(std::acos(1 - rest_drop) + 0.4 * excess, 0.0, 1.3) : 0.0;
    const double away =
        last_hold < 0 ? c.approach
                      : c.approach * (1 - geometry::smootherstep(0, double(first_hold - 3), double(f))) +
                            c.approach * geometry::smootherstep(double(last_hold + 3), double(T - 1), double(f));
    // Reaching low, the shoulders come over the hands; the lean carries them forward of the pelvis.
    const double shoulders_ahead = c.standoff - 0.15 * std::min(1.0, excess / 0.5);
    const double standoff = shoulders_ahead + 0.85 * torso * std::sin(lean[size_t(f)]) + away;
    pelvis[size_t(f)] = horizontal(mid) + standoff * outward;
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
      const double reach_leg = 0.995 * (s.thigh[size_t(side)] + s.shin[size_t(side)]);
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
    BodySolve b = solve_body(s, t);
    // Out of reach: the pelvis follows the hands (the root's part of the IK), a few times.
    for (int iteration = 0; iteration < 4; ++iteration) {
      const Vec3 miss = 0.5 * (b.hand_shortfall[0] + b.hand_shortfall[1]);
      if (geometry::norm(miss) < 1e-4) break;
      t.pelvis = t.pelvis + 1.1 * miss;
      t.pelvis.y = std::max(t.pelvis.y, c.faces_object ? kLowestPelvis : kLowestPelvisUpright);  // a squat, not lower
      b = solve_body(s, t);
    }
    for (int h = 0; h < 2; ++h)
      if (schedule[size_t(f)][size_t(h)]) out.worst_hand_gap = std::max(out.worst_hand_gap, b.hand_gap[size_t(h)]);
    out.local[size_t(f)] = std::move(b.local);
    out.transl[size_t(f)] = b.transl;
  }
  return out;
}

}  // namespace stacom::synth
