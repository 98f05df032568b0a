// engine/synth/sequence.cpp — one procedural sequence, its labels and its quality (see sequence.h).
#include "engine/synth/sequence.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <stdexcept>

#include "engine/body/rotations.h"
#include "engine/body/synthetic_body.h"
#include "engine/geometry/mesh_distance.h"
#include "engine/metrics/metrics.h"

namespace stacom::synth {

namespace {

constexpr int kBodyJoints = body::kSmplxBodyJoints;  // 22: what motion.npz holds

// Anatomical limits: the largest rotation angle (rad) of each body joint from the rest T-pose, generous ranges
// of motion that include twist (the root is free). Index: SMPL-X joint.
constexpr double kJointLimit[kBodyJoints] = {1e9,            // pelvis (global orientation)
                                             2.2, 2.2, 0.8,  // hips, spine1
                                             2.6, 2.6, 0.6,  // knees, spine2
                                             1.2, 1.2, 0.6,  // ankles (with the foot's turn against the shin), spine3
                                             1.0, 1.0, 0.9,  // feet (the toes bend up when the heel lifts), neck
                                             0.6, 0.6, 0.9,  // collars, head
                                             2.8, 2.8,       // shoulders (from the T-pose: arms down is π/2)
                                             2.7, 2.7,       // elbows
                                             2.2, 2.2};      // wrists (flexion with forearm twist)

// Elbows and wrists are limited by their twist about the forearm and the rest of their rotation apart
// (kForearmTwistLimit, kElbowSwingLimit, kWristSwingLimit of body_ik.h).

// Half the thickness of the limb that ends at each joint (the bone from its parent), m: the two people overlap
// where two bones come closer than the sum of theirs.
constexpr double kBoneRadius[kBodyJoints] = {0.0,                // pelvis (no bone)
                                             0.08,  0.08, 0.11,  // pelvis→hips, →spine1
                                             0.07,  0.07, 0.11,  // thighs, →spine2
                                             0.05,  0.05, 0.11,  // shins, →spine3
                                             0.04,  0.04, 0.06,  // feet, neck
                                             0.07,  0.07, 0.10,  // collars, head
                                             0.06,  0.06,        // shoulders (collar→shoulder)
                                             0.05,  0.05,        // upper arms
                                             0.035, 0.035};      // forearms

double rotation_angle(const float* R) {
  const double c = std::clamp((double(R[0]) + R[4] + R[8] - 1) / 2, -1.0, 1.0);
  return std::acos(c);
}

// Closest distance between segments [p0, p1] and [q0, q1].
double segment_distance(const Vec3& p0, const Vec3& p1, const Vec3& q0, const Vec3& q1) {
  const Vec3 d1 = p1 - p0, d2 = q1 - q0, r = p0 - q0;
  const double a = geometry::dot(d1, d1), e = geometry::dot(d2, d2), f = geometry::dot(d2, r);
  double s = 0, t = 0;
  if (a < 1e-12 && e < 1e-12) return geometry::norm(r);
  if (a < 1e-12) {
    t = std::clamp(f / e, 0.0, 1.0);
  } else {
    const double c = geometry::dot(d1, r);
    if (e < 1e-12) {
      s = std::clamp(-c / a, 0.0, 1.0);
    } else {
      const double b = geometry::dot(d1, d2), denom = a * e - b * b;
      s = denom > 1e-12 ? std::clamp((b * f - c * e) / denom, 0.0, 1.0) : 0.0;
      t = (b * s + f) / e;
      if (t < 0)
        t = 0, s = std::clamp(-c / a, 0.0, 1.0);
      else if (t > 1)
        t = 1, s = std::clamp((b - c) / a, 0.0, 1.0);
    }
  }
  return geometry::norm((p0 + s * d1) - (q0 + t * d2));
}

// (T, N, 3) of the listed vertices of a (T, V, 3) vertex array.
std::vector<float> gather_vertices(const Tensor& vertices, const std::vector<int32_t>& which) {
  const int64_t T = vertices.dim(0), V = vertices.dim(1), N = int64_t(which.size());
  std::vector<float> out(size_t(T * N * 3));
  for (int64_t t = 0; t < T; ++t)
    for (int64_t i = 0; i < N; ++i)
      for (int c = 0; c < 3; ++c)
        out[size_t((t * N + i) * 3 + c)] = vertices.data()[(t * V + which[size_t(i)]) * 3 + c];
  return out;
}

}  // namespace

double joint_limit_excess(const std::vector<float>& rotations, int64_t persons, int64_t frames, int* worst_joint) {
  double worst = 0;
  for (int64_t p = 0; p < persons; ++p)
    for (int64_t t = 0; t < frames; ++t)
      for (int j = 1; j < kBodyJoints; ++j) {
        const float* R = &rotations[size_t(((p * frames + t) * kBodyJoints + j) * 9)];
        double excess = rotation_angle(R) - kJointLimit[j];
        if (j >= 18) {  // elbows 18/19, wrists 20/21: twist about the forearm's rest axis (±X), and the swing
          Mat3 m;
          for (int k = 0; k < 9; ++k) m.m[size_t(k)] = R[k];
          const Vec3 axis{j % 2 == 0 ? 1.0 : -1.0, 0, 0};
          const double twist = twist_angle(m, axis);
          const Mat3 swing = m * Mat3::axis_angle(axis, -twist);
          float sw[9];
          for (int k = 0; k < 9; ++k) sw[k] = float(swing.m[size_t(k)]);
          excess = std::max(std::fabs(twist) - kForearmTwistLimit,
                            rotation_angle(sw) - (j < 20 ? kElbowSwingLimit : kWristSwingLimit));
        }
        if (excess > worst) {
          worst = excess;
          if (worst_joint) *worst_joint = j;
        }
      }
  return worst;
}

Tensor contact_frequency(const Tensor& points, const std::vector<HeldPoint>& held) {
  const int64_t N = points.dim(0);
  Tensor score({N});  // score: (N,)
  constexpr double kSigma = 0.05;
  double hi = 0;
  for (int64_t i = 0; i < N; ++i) {
    const Vec3 p{points.data()[i * 3], points.data()[i * 3 + 1], points.data()[i * 3 + 2]};
    double s = 0;
    for (const HeldPoint& h : held) {
      const double d = geometry::norm(p - h.point);
      s += double(h.frames) * std::exp(-d * d / (2 * kSigma * kSigma));
    }
    score.data()[i] = float(s);
    hi = std::max(hi, s);
  }
  for (int64_t i = 0; i < N; ++i) score.data()[i] = hi > 0 ? float(score.data()[i] / hi) : 0.f;
  return score;
}

std::vector<HeldPoint> held_points(const Sequence& q) {
  std::vector<HeldPoint> held;
  const int64_t T = q.contact_valid.empty() ? 0 : q.contact_valid.dim(0);
  for (int p = 0; p < 2; ++p)
    for (int h = 0; h < 2; ++h) {
      HeldPoint k{q.arrangement.people[size_t(p)].hands[size_t(h)].point, 0};
      for (int64_t t = 0; t < T; ++t) k.frames += q.contact_valid.at(t, p, h) > 0.5f ? 1 : 0;
      held.push_back(k);
    }
  return held;
}

Sequence make_sequence(const body::BodyModel& body, const SynthObject& object, MotionType type, uint64_t seed,
                       int64_t index, const SequenceOptions& options) {
  Sequence q;
  q.object = object;
  Rng rng(seed ^ 0x73657175656E6365ull, uint64_t(index));  // "sequence"
  try {
    q.plan = random_plan(object, type, options.frames, rng);
  } catch (const std::invalid_argument& e) {
    q.rejected = e.what();
    return q;
  }
  q.poses = plan_trajectory(q.plan, object);
  const geometry::MeshDistance surface(object.mesh);
  q.arrangement = arrange_carriers(object, surface, rng);
  if (!q.arrangement.rejected.empty()) {
    q.rejected = q.arrangement.rejected;
    return q;
  }
  solve_sequence(body, q, surface, {plan_schedule(q.plan), plan_schedule(q.plan)}, rng, options);
  return q;
}

void solve_sequence(const body::BodyModel& body, Sequence& q, const geometry::MeshDistance& surface,
                    const std::array<ContactSchedule, 2>& schedules, Rng& rng, const SequenceOptions& options) {
  const int64_t T = q.poses.dim(0), P = 2, J = kBodyJoints;
  q.motion = output::MotionFile::zeros(1, T);
  q.rotations.assign(size_t(P * T * J * 9), 0.f);
  q.contact_points = Tensor({T, 2, 2, 3});
  q.contact_valid = Tensor({T, 2, 2});
  std::copy(q.poses.data(), q.poses.data() + T * 16, q.motion.object_poses.begin());
  std::vector<Tensor> vertices(2);
  std::vector<std::vector<Vec3>> bones(2);  // per person, (T × 21) segments as point pairs
  for (int64_t p = 0; p < P; ++p) {
    for (float& b : q.betas[size_t(p)]) b = float(std::clamp(0.7 * rng.normal(), -2.0, 2.0));
    const Skeleton skeleton = make_skeleton(body, q.betas[size_t(p)].data(), 10);
    const CarrierMotion m = carrier_motion(skeleton, q.arrangement.people[size_t(p)], schedules[size_t(p)], q.poses);
    if (m.worst_hand_gap > q.quality.reach_gap) q.quality.reach_gap = m.worst_hand_gap, q.quality.reach_person = int(p);
    if (m.worst_hand_gap > options.bounds.hand_drift && !options.finish_unreachable) {
      char line[160];
      std::snprintf(line, sizeof line, "unreachable grasp: person %d's arms end %.3f m short of a grasp point", int(p),
                    m.worst_hand_gap);
      q.rejected = line;
      return;
    }
    Tensor rot({T, J, 9}), betas({T, 10}), transl({T, 3});
    for (int64_t t = 0; t < T; ++t) {
      for (int64_t j = 0; j < J; ++j)
        for (int k = 0; k < 9; ++k) {
          const float v = float(m.local[size_t(t)][size_t(j)].m[size_t(k)]);
          rot.data()[(t * J + j) * 9 + k] = v;
          q.rotations[size_t(((p * T + t) * J + j) * 9 + k)] = v;
        }
      for (int b = 0; b < 10; ++b) betas.at(t, b) = q.betas[size_t(p)][size_t(b)];
      for (int c = 0; c < 3; ++c) transl.at(t, c) = float(m.transl[size_t(t)][c]);
      // motion.npz: axis-angles of the root and the 21 body joints, translation, contacts.
      for (int64_t j = 0; j < J; ++j) {
        float aa[3];
        body::matrix_to_axis_angle(&rot.data()[(t * J + j) * 9], aa);
        for (int c = 0; c < 3; ++c) {
          if (j == 0)
            q.motion.global_orient[size_t((p * T + t) * 3 + c)] = aa[c];
          else
            q.motion.body_pose[size_t(((p * T + t) * (J - 1) + (j - 1)) * 3 + c)] = aa[c];
        }
      }
      for (int c = 0; c < 3; ++c) q.motion.transl[size_t((p * T + t) * 3 + c)] = transl.at(t, c);
      for (int h = 0; h < 2; ++h) {
        for (int c = 0; c < 3; ++c) {
          q.contact_points.at(t, p, h, c) = float(m.grasp_world[size_t(t)][size_t(h)][c]);
          q.motion.contact_points[size_t(((t * P + p) * 2 + h) * 3 + c)] = q.contact_points.at(t, p, h, c);
        }
        q.contact_valid.at(t, p, h) = m.contact[size_t(t)][size_t(h)];
        q.motion.contact_valid[size_t((t * P + p) * 2 + h)] = q.contact_valid.at(t, p, h);
      }
    }
    for (int b = 0; b < 10; ++b) q.motion.betas[size_t(p * 10 + b)] = q.betas[size_t(p)][size_t(b)];
    body::BodyRequest request;
    request.vertices = true;
    const body::BodyOutputs bo = body::body_forward(body, rot, betas, transl, request);
    const int64_t joints = std::min<int64_t>(bo.joints.dim(1), output::kMotionJoints);
    for (int64_t t = 0; t < T; ++t)
      for (int64_t j = 0; j < joints; ++j)
        for (int c = 0; c < 3; ++c)
          q.motion.joints[size_t(((p * T + t) * output::kMotionJoints + j) * 3 + c)] = bo.joints.at(t, j, c);
    for (int64_t t = 0; t < T; ++t)
      for (int64_t j = 1; j < J; ++j) {
        const int64_t parent = body.parents[size_t(j)];
        bones[size_t(p)].push_back(
            {bo.joints.at(t, parent, 0), bo.joints.at(t, parent, 1), bo.joints.at(t, parent, 2)});
        bones[size_t(p)].push_back({bo.joints.at(t, j, 0), bo.joints.at(t, j, 1), bo.joints.at(t, j, 2)});
      }
    for (int64_t t = 1; t + 1 < T; ++t)
      for (int64_t j = 0; j < J; ++j) {
        double a2 = 0;
        for (int c = 0; c < 3; ++c) {
          const double a =
              (double(bo.joints.at(t + 1, j, c)) - 2.0 * bo.joints.at(t, j, c) + bo.joints.at(t - 1, j, c)) * kFps *
              kFps;
          a2 += a * a;
        }
        q.quality.joint_acceleration_max = std::max(q.quality.joint_acceleration_max, std::sqrt(a2));
      }
    vertices[size_t(p)] = bo.vertices;
  }

  // Quality, with the evaluation metrics' definitions.
  Quality& Q = q.quality;
  const std::vector<uint8_t> valid(size_t(T), 1);
  metrics::MeanAccumulator drift, sliding;
  metrics::PenetrationStats hand_pen;
  double floor = 0;
  const int64_t V = body.num_vertices;
  for (int64_t p = 0; p < P; ++p) {
    const Tensor& verts = vertices[size_t(p)];
    for (int64_t i = 0; i < T * V; ++i) floor = std::min(floor, double(verts.data()[i * 3 + 1]));
    for (int h = 0; h < 2; ++h) {
      const std::vector<float> hand =
          gather_vertices(verts, metrics::vertices_of_joints(body, metrics::hand_joints(h)));
      const int64_t n = int64_t(hand.size()) / (3 * T);
      std::vector<float> target(static_cast<size_t>(T * 3));
      std::vector<uint8_t> touching(static_cast<size_t>(T));
      for (int64_t t = 0; t < T; ++t) {
        for (int c = 0; c < 3; ++c) target[size_t(t * 3 + c)] = q.contact_points.at(t, p, h, c);
        touching[size_t(t)] = q.contact_valid.at(t, p, h) > 0.5f ? 1 : 0;
      }
      for (int64_t t = 0; t < T; ++t) {  // per frame, for the maximum
        if (!touching[size_t(t)]) continue;
        metrics::MeanAccumulator one;
        metrics::add_hand_drift(&hand[size_t(t * n * 3)], 1, n, &target[size_t(t * 3)], &touching[size_t(t)], &valid[0],
                                one);
        Q.hand_drift_max = std::max(Q.hand_drift_max, one.mean());
        drift.merge(one);
      }
      metrics::add_penetration(surface, q.poses.data(), hand.data(), T, n, valid.data(), hand_pen);
      const std::vector<float> foot =
          gather_vertices(verts, metrics::vertices_of_joints(body, metrics::foot_joints(h)));
      metrics::add_foot_sliding(foot.data(), T, int64_t(foot.size()) / (3 * T), valid.data(), sliding);
    }
  }
  // The rest of each body (every vertex that is not a hand's) against the object: knees, legs and torso.
  {
    std::vector<int32_t> rest;
    std::vector<uint8_t> is_hand(static_cast<size_t>(V), 0);
    for (int h = 0; h < 2; ++h)
      for (int32_t v : metrics::vertices_of_joints(body, metrics::hand_joints(h))) is_hand[size_t(v)] = 1;
    for (int32_t v = 0; v < int32_t(V); ++v)
      if (!is_hand[size_t(v)]) rest.push_back(v);
    metrics::PenetrationStats body_pen;
    for (int64_t p = 0; p < P; ++p) {
      const std::vector<float> verts = gather_vertices(vertices[size_t(p)], rest);
      metrics::add_penetration(surface, q.poses.data(), verts.data(), T, int64_t(rest.size()), valid.data(), body_pen);
    }
    Q.body_penetration_max = body_pen.max_depth;
  }
  Q.hand_drift_mean = drift.count ? drift.mean() : 0.0;
  Q.hand_penetration_max = hand_pen.max_depth;
  Q.floor_penetration_max = -floor;
  Q.foot_sliding = sliding.mean();
  Q.body_gap_min = std::numeric_limits<double>::infinity();
  for (int64_t t = 0; t < T; ++t)
    for (int64_t a = 0; a < J - 1; ++a)
      for (int64_t b = 0; b < J - 1; ++b) {
        const size_t ia = size_t((t * (J - 1) + a) * 2), ib = size_t((t * (J - 1) + b) * 2);
        Q.body_gap_min =
            std::min(Q.body_gap_min, segment_distance(bones[0][ia], bones[0][ia + 1], bones[1][ib], bones[1][ib + 1]) -
                                         kBoneRadius[a + 1] - kBoneRadius[b + 1]);
      }
  int worst_joint = 0;
  Q.joint_limit_worst = joint_limit_excess(q.rotations, P, T, &worst_joint);
  const QualityBounds& B = options.bounds;
  char line[200];
  // The first bound broken, in this order, names the rejection ("hand drift 0.0432 m > 0.020 m").
  const auto over = [&](const char* what, double value, double bound, const char* unit) {
    if (!(value > bound)) return false;
    std::snprintf(line, sizeof line, "%s %.4f %s > %.3f %s", what, value, unit, bound, unit);
    Q.rejected = line;
    return true;
  };
  if (Q.reach_gap > B.hand_drift) {
    std::snprintf(line, sizeof line, "unreachable grasp: person %d's arms end %.3f m short of a grasp point",
                  Q.reach_person, Q.reach_gap);
    Q.rejected = line;
  } else if (over("hand drift", Q.hand_drift_max, B.hand_drift, "m") ||
             over("hand penetration", Q.hand_penetration_max, B.hand_penetration, "m") ||
             over("body penetration", Q.body_penetration_max, B.body_penetration, "m") ||
             over("floor penetration", Q.floor_penetration_max, B.floor_penetration, "m") ||
             over("foot sliding", Q.foot_sliding, B.foot_sliding, "m/s")) {
  } else if (Q.body_gap_min < B.body_gap) {
    std::snprintf(line, sizeof line, "the two people's limbs overlap: clearance %.3f m < %.3f m", Q.body_gap_min,
                  B.body_gap);
    Q.rejected = line;
  } else if (Q.joint_acceleration_max > B.joint_acceleration) {
    std::snprintf(line, sizeof line, "jitter: a joint accelerates %.1f m/s^2 > %.1f m/s^2", Q.joint_acceleration_max,
                  B.joint_acceleration);
    Q.rejected = line;
  } else if (Q.joint_limit_worst > 0) {
    std::snprintf(line, sizeof line, "%s past its joint limit: %.3f rad (joint %d)",
                  body::kSmplxJointNames[worst_joint], Q.joint_limit_worst, worst_joint);
    Q.rejected = line;
  }
  q.rejected = Q.rejected;
  q.motion.meta_json = "{}";
}

}  // namespace stacom::synth
