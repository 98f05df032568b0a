// engine/synth/body_ik.cpp — skeleton, forward kinematics and the analytic whole-body solve (see body_ik.h).
#include "engine/synth/body_ik.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "engine/metrics/metrics.h"

namespace stacom::synth {

namespace {

constexpr int kHands = 2;
constexpr double kMaxDorsiflexion = 0.5;  // rad the shin tips forward over a flat foot before the heel lifts

Vec3 any_perpendicular(const Vec3& d) {
  const Vec3 axis = std::fabs(d.x) < 0.9 ? Vec3{1, 0, 0} : Vec3{0, 1, 0};
  return normalized(geometry::cross(d, axis));
}

// The rotation about +Y by `yaw`.
Mat3 yaw_rotation(double yaw) { return Mat3::axis_angle({0, 1, 0}, yaw); }

}  // namespace

double twist_angle(const Mat3& R, const Vec3& axis) {
  // The quaternion of R (Shepperd's branch on the trace), then the twist part about `axis`: 2·atan2(q⃗·a, w).
  const auto& m = R.m;
  double w, x, y, z;
  const double tr = m[0] + m[4] + m[8];
  if (tr > 0) {
    const double s = 2 * std::sqrt(1 + tr);
    w = s / 4, x = (m[7] - m[5]) / s, y = (m[2] - m[6]) / s, z = (m[3] - m[1]) / s;
  } else if (m[0] > m[4] && m[0] > m[8]) {
    const double s = 2 * std::sqrt(1 + m[0] - m[4] - m[8]);
    w = (m[7] - m[5]) / s, x = s / 4, y = (m[1] + m[3]) / s, z = (m[2] + m[6]) / s;
  } else if (m[4] > m[8]) {
    const double s = 2 * std::sqrt(1 + m[4] - m[0] - m[8]);
    w = (m[2] - m[6]) / s, x = (m[1] + m[3]) / s, y = s / 4, z = (m[5] + m[7]) / s;
  } else {
    const double s = 2 * std::sqrt(1 + m[8] - m[0] - m[4]);
    w = (m[3] - m[1]) / s, x = (m[2] + m[6]) / s, y = (m[5] + m[7]) / s, z = s / 4;
  }
  const Vec3 a = normalized(axis);
  double t = 2 * std::atan2(x * a.x + y * a.y + z * a.z, w);
  constexpr double kPi = 3.14159265358979323846;
  if (t > kPi) t -= 2 * kPi;
  if (t < -kPi) t += 2 * kPi;
  return t;
}

Vec3 Mat3::operator*(const Vec3& v) const {
  return {m[0] * v.x + m[1] * v.y + m[2] * v.z, m[3] * v.x + m[4] * v.y + m[5] * v.z,
          m[6] * v.x + m[7] * v.y + m[8] * v.z};
}

Mat3 Mat3::operator*(const Mat3& o) const {
  Mat3 r;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      r.m[size_t(i * 3 + j)] = m[size_t(i * 3)] * o.m[size_t(j)] + m[size_t(i * 3 + 1)] * o.m[size_t(3 + j)] +
                               m[size_t(i * 3 + 2)] * o.m[size_t(6 + j)];
  return r;
}

Mat3 Mat3::transposed() const {
  Mat3 r;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) r.m[size_t(i * 3 + j)] = m[size_t(j * 3 + i)];
  return r;
}

Mat3 Mat3::axis_angle(const Vec3& axis, double angle) {
  const Vec3 a = normalized(axis);
  const double c = std::cos(angle), s = std::sin(angle), k = 1 - c;
  Mat3 r;
  r.m = {c + a.x * a.x * k,       a.x * a.y * k - a.z * s, a.x * a.z * k + a.y * s,
         a.y * a.x * k + a.z * s, c + a.y * a.y * k,       a.y * a.z * k - a.x * s,
         a.z * a.x * k - a.y * s, a.z * a.y * k + a.x * s, c + a.z * a.z * k};
  return r;
}

Mat3 Mat3::from_columns(const Vec3& a, const Vec3& b, const Vec3& c) {
  Mat3 r;
  r.m = {a.x, b.x, c.x, a.y, b.y, c.y, a.z, b.z, c.z};
  return r;
}

Vec3 normalized(const Vec3& v) {
  const double n = geometry::norm(v);
  return n > 1e-12 ? v * (1.0 / n) : Vec3{0, 0, 0};
}

Mat3 limit_swing_twist(const Mat3& R, const Vec3& axis, double max_swing, double max_twist) {
  const double twist = twist_angle(R, axis);
  const Mat3 swing = R * Mat3::axis_angle(axis, -twist);
  const double c = std::clamp((swing.m[0] + swing.m[4] + swing.m[8] - 1) / 2, -1.0, 1.0), angle = std::acos(c);
  Mat3 limited_swing = swing;
  if (angle > max_swing) {
    // The swing's axis: from its skew part, or near a half turn from the largest column of R + I.
    Vec3 u{swing.m[7] - swing.m[5], swing.m[2] - swing.m[6], swing.m[3] - swing.m[1]};
    if (geometry::norm(u) < 1e-6) {
      double best = -1;
      for (int col = 0; col < 3; ++col) {
        const Vec3 v{swing.m[size_t(col)] + (col == 0), swing.m[size_t(3 + col)] + (col == 1),
                     swing.m[size_t(6 + col)] + (col == 2)};
        if (geometry::norm(v) > best) best = geometry::norm(v), u = v;
      }
    }
    limited_swing = Mat3::axis_angle(u, max_swing);
  }
  return limited_swing * Mat3::axis_angle(axis, std::clamp(twist, -max_twist, max_twist));
}

Mat3 align_frames(const Vec3& dir, const Vec3& pole, const Vec3& to_dir, const Vec3& to_pole) {
  const auto frame = [](const Vec3& d, const Vec3& p) {
    const Vec3 e1 = normalized(d);
    Vec3 e2 = p - e1 * geometry::dot(p, e1);
    e2 = geometry::norm(e2) > 1e-9 ? normalized(e2) : any_perpendicular(e1);
    return Mat3::from_columns(e1, e2, geometry::cross(e1, e2));
  };
  return frame(to_dir, to_pole) * frame(dir, pole).transposed();
}

Skeleton make_skeleton(const body::BodyModel& model, const float* betas, int num_betas) {
  if (model.num_joints != body::kSmplxJoints)
    throw std::invalid_argument("synth: the body must have SMPL-X's 55 joints, got " +
                                std::to_string(model.num_joints));
  Skeleton s;
  const int J = model.num_joints, B = std::min({num_betas, model.num_betas, 10});
  s.parents = model.parents;
  s.rest.resize(size_t(J));
  for (int j = 0; j < J; ++j)
    for (int c = 0; c < 3; ++c) {
      double v = model.j_template[size_t(j * 3 + c)];
      for (int b = 0; b < B; ++b) v += double(model.j_shapedirs[size_t((j * 3 + c) * model.num_betas + b)]) * betas[b];
      s.rest[size_t(j)][c] = v;
    }
  // The shaped rest vertices give the soles, the head's top and the palms.
  std::vector<Vec3> verts(size_t(model.num_vertices));
  double lo = 1e300, hi = -1e300;
  for (int v = 0; v < model.num_vertices; ++v) {
    for (int c = 0; c < 3; ++c) {
      double x = model.v_template[size_t(v * 3 + c)];
      for (int b = 0; b < B; ++b) x += double(model.shapedirs[size_t((v * 3 + c) * model.num_betas + b)]) * betas[b];
      verts[size_t(v)][c] = x;
    }
    lo = std::min(lo, verts[size_t(v)].y);
    hi = std::max(hi, verts[size_t(v)].y);
  }
  s.sole_y = lo;
  s.height = hi - lo;
  for (int h = 0; h < kHands; ++h) {
    const int wrist = h == 0 ? joint::kLeftWrist : joint::kRightWrist,
              middle = h == 0 ? joint::kLeftMiddle1 : joint::kRightMiddle1;
    const Vec3 centre = s.rest[size_t(wrist)] + 0.55 * (s.rest[size_t(middle)] - s.rest[size_t(wrist)]);
    // The palm faces −Y in the rest T-pose: the hand touches a surface it lies flat on with its lowest vertex
    // within 6 cm of the palm's centre (the contact point), and nothing of it goes into the surface.
    Vec3 lowest = centre;
    for (int32_t v : metrics::vertices_of_joints(model, metrics::hand_joints(h))) {
      const Vec3& p = verts[size_t(v)];
      if (std::hypot(p.x - centre.x, p.z - centre.z) < 0.06 && p.y < lowest.y) lowest = p;
    }
    s.palm[size_t(h)] = lowest;
    const int shoulder = h == 0 ? joint::kLeftShoulder : joint::kRightShoulder,
              elbow = h == 0 ? joint::kLeftElbow : joint::kRightElbow;
    const int hip = h == 0 ? joint::kLeftHip : joint::kRightHip, knee = h == 0 ? joint::kLeftKnee : joint::kRightKnee;
    const int ankle = h == 0 ? joint::kLeftAnkle : joint::kRightAnkle;
    s.upper_arm[size_t(h)] = geometry::norm(s.rest[size_t(elbow)] - s.rest[size_t(shoulder)]);
    s.forearm[size_t(h)] = geometry::norm(s.rest[size_t(wrist)] - s.rest[size_t(elbow)]);
    s.thigh[size_t(h)] = geometry::norm(s.rest[size_t(knee)] - s.rest[size_t(hip)]);
    s.shin[size_t(h)] = geometry::norm(s.rest[size_t(ankle)] - s.rest[size_t(knee)]);
  }
  s.hip_width = geometry::norm(s.rest[joint::kLeftHip] - s.rest[joint::kRightHip]);
  return s;
}

WorldPose forward_kinematics(const Skeleton& s, const std::vector<Mat3>& local, const Vec3& transl) {
  const int J = s.joints();
  WorldPose w;
  w.global.resize(size_t(J));
  w.joints.resize(size_t(J));
  for (int j = 0; j < J; ++j) {
    const int p = s.parents[size_t(j)];
    if (p < 0) {
      w.global[size_t(j)] = local[size_t(j)];
      w.joints[size_t(j)] = s.rest[size_t(j)] + transl;
    } else {
      w.global[size_t(j)] = w.global[size_t(p)] * local[size_t(j)];
      w.joints[size_t(j)] = w.joints[size_t(p)] + w.global[size_t(p)] * (s.rest[size_t(j)] - s.rest[size_t(p)]);
    }
  }
  return w;
}

TwoBone solve_two_bone(const Vec3& root, const Vec3& target, double l1, double l2, const Vec3& pole) {
  TwoBone r;
  Vec3 to = target - root;
  double d = geometry::norm(to);
  const Vec3 u = d > 1e-9 ? to * (1.0 / d) : Vec3{0, -1, 0};
  const double longest = (l1 + l2) * 0.9999, shortest = std::fabs(l1 - l2) * 1.0001 + 1e-6;
  if (d > longest) {
    r.reached = false;
    r.gap = d - longest;
    d = longest;
  } else if (d < shortest) {
    d = shortest;
  }
  Vec3 v = pole - u * geometry::dot(pole, u);
  v = geometry::norm(v) > 1e-9 ? normalized(v) : any_perpendicular(u);
  const double cos_a = std::clamp((l1 * l1 + d * d - l2 * l2) / (2 * l1 * d), -1.0, 1.0);
  const double sin_a = std::sqrt(std::max(0.0, 1 - cos_a * cos_a));
  r.middle = root + l1 * (cos_a * u + sin_a * v);
  r.bend = v;
  r.end = root + d * u;
  return r;
}

Vec3 palm_position(const Skeleton& s, const WorldPose& pose, int hand) {
  const int wrist = hand == 0 ? joint::kLeftWrist : joint::kRightWrist;
  return pose.joints[size_t(wrist)] + pose.global[size_t(wrist)] * (s.palm[size_t(hand)] - s.rest[size_t(wrist)]);
}

BodySolve solve_body(const Skeleton& s, const BodyTargets& t) {
  const int J = s.joints();
  BodySolve out;
  out.local.assign(size_t(J), Mat3{});
  std::vector<Mat3>& L = out.local;
  const Mat3 facing = yaw_rotation(t.yaw);
  // Pelvis and spine: the yaw, then the lean about the body's left axis (+X rest): half of it a hinge at the hips
  // (the pelvis tips, the legs' solve takes it back), the other half spread over the three spine joints.
  L[joint::kPelvis] = facing * Mat3::axis_angle({1, 0, 0}, t.lean / 2);
  for (int j : {joint::kSpine1, joint::kSpine2, joint::kSpine3}) L[size_t(j)] = Mat3::axis_angle({1, 0, 0}, t.lean / 6);
  out.transl = t.pelvis - s.rest[joint::kPelvis];
  WorldPose w = forward_kinematics(s, L, out.transl);

  // Head: yaw and pitch towards the look-at point, split between neck and head, within ±60° / ±40°.
  {
    const Mat3 torso = w.global[joint::kSpine3];
    const Vec3 d = torso.transposed() * (t.look_at - w.joints[joint::kHead]);  // in the torso's rest frame
    const double yaw = std::clamp(std::atan2(d.x, d.z), -1.05, 1.05);
    const double pitch = std::clamp(std::atan2(-d.y, std::hypot(d.x, d.z)), -0.7, 0.7);
    const Mat3 turn = Mat3::axis_angle({0, 1, 0}, yaw / 2) * Mat3::axis_angle({1, 0, 0}, pitch / 2);
    L[joint::kNeck] = turn;
    L[joint::kHead] = turn;
  }

  // Legs: hip → knee → ankle with the knee forward; the foot flat, turned to its footprint's yaw.
  for (int side = 0; side < 2; ++side) {
    const int hip = side == 0 ? joint::kLeftHip : joint::kRightHip,
              knee = side == 0 ? joint::kLeftKnee : joint::kRightKnee;
    const int ankle = side == 0 ? joint::kLeftAnkle : joint::kRightAnkle,
              foot = side == 0 ? joint::kLeftFoot : joint::kRightFoot;
    Mat3 foot_frame = yaw_rotation(t.foot_yaw[size_t(side)]);
    const Vec3 forward = foot_frame * Vec3{0, 0, 1};
    double heel_lift = 0;
    TwoBone leg = solve_two_bone(w.joints[size_t(hip)], t.ankle[size_t(side)], s.thigh[size_t(side)],
                                 s.shin[size_t(side)], forward);
    // A shin tipped forward further than the ankle bends (deep squats) lifts the heel: the foot pitches about its
    // toe joint, which stays where the flat foot had it, and the leg is solved again to the raised ankle.
    const Vec3 shin_up = normalized(leg.middle - leg.end);
    const double tip = std::atan2(geometry::dot(shin_up, forward), shin_up.y) - kMaxDorsiflexion;
    if (tip > 0) {
      const Vec3 toe = t.ankle[size_t(side)] + foot_frame * (s.rest[size_t(foot)] - s.rest[size_t(ankle)]);
      heel_lift = std::min(tip, 0.9);
      foot_frame = foot_frame * Mat3::axis_angle({1, 0, 0}, heel_lift);
      const Vec3 raised = toe + foot_frame * (s.rest[size_t(ankle)] - s.rest[size_t(foot)]);
      leg = solve_two_bone(w.joints[size_t(hip)], raised, s.thigh[size_t(side)], s.shin[size_t(side)], forward);
    }
    const Vec3 thigh_rest = s.rest[size_t(knee)] - s.rest[size_t(hip)],
               shin_rest = s.rest[size_t(ankle)] - s.rest[size_t(knee)];
    // Both bones take the bend direction as their pole: the knee turns about one hinge axis.
    const Mat3 g_hip = align_frames(thigh_rest, {0, 0, 1}, leg.middle - w.joints[size_t(hip)], leg.bend);
    const Mat3 g_knee = align_frames(shin_rest, {0, 0, 1}, leg.end - leg.middle, leg.bend);
    L[size_t(hip)] = w.global[joint::kPelvis].transposed() * g_hip;
    L[size_t(knee)] = g_hip.transposed() * g_knee;
    L[size_t(ankle)] = g_knee.transposed() * foot_frame;
    L[size_t(foot)] = Mat3::axis_angle({1, 0, 0}, -heel_lift);  // the toes stay flat on the floor
  }

  // Arms: shoulder → elbow → wrist with the elbow back and out; the hand's palm on its grasp point, facing into
  // the surface, fingers continuing the forearm along the surface; or hanging relaxed, blended by `reach`.
  w = forward_kinematics(s, L, out.transl);
  for (int h = 0; h < kHands; ++h) {
    const int shoulder = h == 0 ? joint::kLeftShoulder : joint::kRightShoulder,
              elbow = h == 0 ? joint::kLeftElbow : joint::kRightElbow;
    const int wrist = h == 0 ? joint::kLeftWrist : joint::kRightWrist,
              collar = h == 0 ? joint::kLeftCollar : joint::kRightCollar;
    const double side = h == 0 ? 1.0 : -1.0;  // the rest arm points along +X (left) or −X (right)
    const Vec3 S = w.joints[size_t(shoulder)];
    const Mat3& torso = w.global[size_t(collar)];
    // Relaxed: the wrist below the shoulder, a little forward and out; the palm facing the thigh.
    const double arm = s.upper_arm[size_t(h)] + s.forearm[size_t(h)];
    const Vec3 relaxed_wrist = S + torso * Vec3{side * 0.08, -0.93 * arm, 0.12};
    const Vec3 relaxed_palm_dir = torso * Vec3{-side, 0, 0}, relaxed_fingers = torso * Vec3{0, -1, 0.15};
    const Vec3 rest_fingers = Vec3{side, 0, 0}, rest_palm = Vec3{0, -1, 0};
    const Vec3 palm_offset_rest = s.palm[size_t(h)] - s.rest[size_t(wrist)];
    Vec3 wrist_target = relaxed_wrist;
    Mat3 g_hand = align_frames(rest_fingers, rest_palm, relaxed_fingers, relaxed_palm_dir);
    // With a grasp, twice more: the fingers then continue the solved forearm, laid onto the surface (the least
    // wrist bend that puts the palm flat on it).
    const Vec3 pole = torso * Vec3{side * 0.5, -0.3, -1.0};  // elbows back, down and out
    const Vec3 upper_rest = s.rest[size_t(elbow)] - s.rest[size_t(shoulder)],
               fore_rest = s.rest[size_t(wrist)] - s.rest[size_t(elbow)];
    TwoBone a;
    Vec3 forearm_dir;
    for (int pass = 0; pass < (t.grasp[size_t(h)] ? 3 : 1); ++pass) {
      if (t.grasp[size_t(h)]) {
        const Vec3 n = normalized(t.palm_normal[size_t(h)]);
        // First pass: the way the arm reaches, horizontally, tipped down by about 25°.
        Vec3 along = pass == 0 ? normalized(Vec3{t.palm_point[size_t(h)].x - S.x, 0, t.palm_point[size_t(h)].z - S.z}) +
                                     Vec3{0, -0.45, 0}
                               : forearm_dir;
        along = along - n * geometry::dot(along, n);
        if (geometry::norm(along) < 1e-6) along = any_perpendicular(n);
        const Mat3 g_grasp = align_frames(rest_fingers, rest_palm, along, -1.0 * n);
        const Vec3 grasp_wrist = t.palm_point[size_t(h)] - g_grasp * palm_offset_rest;
        const double r = std::clamp(t.reach[size_t(h)], 0.0, 1.0);
        // Coming in from outside the surface: the path bows out along the normal (10 cm at its middle).
        wrist_target = (1 - r) * relaxed_wrist + r * grasp_wrist + 0.1 * std::sin(3.14159265358979323846 * r) * n;
        const Vec3 fingers = normalized((1 - r) * relaxed_fingers + r * along);
        const Vec3 palm_dir = normalized((1 - r) * relaxed_palm_dir + r * (-1.0 * n));
        g_hand = r >= 1 ? g_grasp : align_frames(rest_fingers, rest_palm, fingers, palm_dir);
      }
      a = solve_two_bone(S, wrist_target, s.upper_arm[size_t(h)], s.forearm[size_t(h)], pole);
      forearm_dir = normalized(a.end - a.middle);
    }
    const Mat3 g_shoulder = align_frames(upper_rest, {0, 0, -1}, a.middle - S, a.bend);
    const Mat3 g_elbow = align_frames(fore_rest, {0, 0, -1}, a.end - a.middle, a.bend);
    // The forearm's twist (pronation/supination, up to ±1.6 rad) takes what it can of the hand's turn about the
    // forearm; the wrist keeps the rest. A twist about the forearm's own axis leaves the wrist where it is.
    const Vec3 forearm_axis = normalized(fore_rest);
    const double twist = std::clamp(twist_angle(g_elbow.transposed() * g_hand, forearm_axis), -1.6, 1.6);
    const Mat3 g_forearm = g_elbow * Mat3::axis_angle(forearm_axis, twist);
    L[size_t(shoulder)] = torso.transposed() * g_shoulder;
    L[size_t(elbow)] = g_shoulder.transposed() * g_forearm;
    // The wrist within its limits (with 1 % to spare); a hand that would need more turns less and lies a little off.
    L[size_t(wrist)] = limit_swing_twist(g_forearm.transposed() * g_hand, forearm_axis, 0.99 * kWristSwingLimit,
                                         0.99 * kForearmTwistLimit);
    if (t.grasp[size_t(h)]) out.hand_shortfall[size_t(h)] = wrist_target - a.end;
    if (t.grasp[size_t(h)] && t.reach[size_t(h)] >= 1) {
      out.hand_reached[size_t(h)] = a.reached;
      out.hand_gap[size_t(h)] = a.gap;
    }
  }
  return out;
}

}  // namespace stacom::synth
