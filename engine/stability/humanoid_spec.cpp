// engine/stability/humanoid_spec.cpp — see humanoid_spec.h.
#include "engine/stability/humanoid_spec.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <vector>

#include <Eigen/Eigenvalues>

#include "engine/body/synthetic_body.h"

namespace stacom::stability {

namespace {

constexpr int kSegments = body::kSmplxBodyJoints;  // 22

double gain_of(int joint) {
  switch (joint) {
    case 1:
    case 2:
    case 3:
    case 6:
    case 9:
      return 500;  // hips, spine
    case 4:
    case 5:
    case 13:
    case 14:
      return 400;  // knees, collars (they carry the whole arm)
    case 7:
    case 8:
    case 16:
    case 17:
      return 200;  // ankles, shoulders
    case 12:
      return 150;  // neck
    case 18:
    case 19:
      return 120;  // elbows
    case 15:
      return 80;  // head
    default:
      return 50;  // feet, wrists (and the root, which is kinematic)
  }
}

// Joint limits: symmetric bounds of the local rotation vector on each axis of the rest frame. The rotation vector
// mixes a joint's axes (an elbow flexed with the arm down shows on y and z), so each joint gets its widest human
// range on all three: they stop a limp or wildly driven limb from folding through itself, not a motion's poses
// (procedural motions reach 1.6 rad at the hips, 2.4 at the elbows, 0.9 at the feet). The feet have none: limited,
// the light feet in ground contact spun up past 200 rad/s in the physical check (3 of 10 runs of docs/STABILITY.md
// §6), unlimited none did.
double limit_of(int joint) {
  switch (joint) {
    case 1:
    case 2:
      return 2.5;  // hips
    case 4:
    case 5:
      return 2.7;  // knees
    case 7:
    case 8:
      return 1.2;  // ankles
    case 3:
    case 6:
    case 9:
      return 1.0;  // spine
    case 12:
    case 15:
      return 1.2;  // neck, head
    case 13:
    case 14:
      return 0.8;  // collars
    case 16:
    case 17:
      return 3.0;  // shoulders
    case 18:
    case 19:
      return 2.8;  // elbows
    default:
      return 1.8;  // wrists
  }
}

double quantile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  const size_t k = std::min(v.size() - 1, size_t(q * double(v.size() - 1) + 0.5));
  std::nth_element(v.begin(), v.begin() + std::ptrdiff_t(k), v.end());
  return v[k];
}

constexpr int kLeftWristJoint = 20, kRightWristJoint = 21;

// The box of a hand: its vertices' principal axes, and along each the span between the q and 1 − q quantiles.
void fit_box(const std::vector<Eigen::Vector3d>& P, double q, physics::SegmentSpec& s) {
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& p : P) mean += p;
  mean /= double(P.size());
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const auto& p : P) cov += (p - mean) * (p - mean).transpose();
  Eigen::Matrix3d axes = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(cov).eigenvectors();
  if (axes.determinant() < 0) axes.col(0) = -axes.col(0);
  Eigen::Vector3d centre = mean;
  for (int k = 0; k < 3; ++k) {
    std::vector<double> t;
    for (const auto& p : P) t.push_back((p - mean).dot(axes.col(k)));
    const double lo = quantile(t, q), hi = quantile(t, 1 - q);
    s.box_size[k] = std::max(0.01, hi - lo);
    centre += 0.5 * (lo + hi) * axes.col(k);
  }
  s.box_axes = axes;
  s.box_centre = centre;
}

}  // namespace

physics::HumanoidSpec humanoid_spec(const body::BodyModel& model, const float* betas, int num_betas,
                                    const HumanoidFit& fit) {
  if (model.num_joints < kSegments) throw std::invalid_argument("humanoid_spec: the body needs SMPL-X's joint tree");
  const int64_t J = model.num_joints, V = model.num_vertices;
  Tensor rot({1, J, 9}), shape({1, std::max(1, num_betas)}), transl({1, 3});
  for (int64_t j = 0; j < J; ++j) rot.at(0, j, 0) = rot.at(0, j, 4) = rot.at(0, j, 8) = 1.f;
  for (int b = 0; b < num_betas; ++b) shape.at(0, b) = betas[b];
  body::BodyRequest request;
  request.vertices = true;
  const body::BodyOutputs rest = body::body_forward(model, rot, shape, transl, request);

  // Each vertex to the body joint (0..21) whose bone skins it most: joints past the body's go to their ancestor.
  std::vector<std::vector<Eigen::Vector3d>> points(kSegments);
  for (int64_t v = 0; v < V; ++v) {
    int best = 0;
    for (int64_t j = 1; j < J; ++j)
      if (model.weights[size_t(v * J + j)] > model.weights[size_t(v * J + best)]) best = int(j);
    while (best >= kSegments) best = model.parents[size_t(best)];
    points[size_t(best)].emplace_back(rest.vertices.at(0, v, 0), rest.vertices.at(0, v, 1), rest.vertices.at(0, v, 2));
  }

  physics::HumanoidSpec spec;
  for (int j = 0; j < kSegments; ++j) {
    physics::SegmentSpec s;
    s.name = body::kSmplxJointNames[j];
    s.parent = j == 0 ? -1 : model.parents[size_t(j)];
    s.joint = {rest.joints.at(0, j, 0), rest.joints.at(0, j, 1), rest.joints.at(0, j, 2)};
    s.kp = gain_of(j);
    s.kd = s.kp / 10;
    if (j > 0 && fit.joint_limits && j != 10 && j != 11) {  // the feet: see limit_of
      s.limit_hi.setConstant(limit_of(j));
      s.limit_lo = -s.limit_hi;
    }
    const std::vector<Eigen::Vector3d>& P = points[size_t(j)];
    if (P.size() < 4) {  // too few vertices to fit: a small sphere at the joint
      s.a = s.b = s.joint;
      s.radius = 0.03;
    } else {
      Eigen::Vector3d mean = Eigen::Vector3d::Zero();
      for (const auto& p : P) mean += p;
      mean /= double(P.size());
      Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
      for (const auto& p : P) cov += (p - mean) * (p - mean).transpose();
      const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
      const Eigen::Vector3d u = eig.eigenvectors().col(2);  // the largest
      std::vector<double> along, across;
      for (const auto& p : P) {
        const double t = (p - mean).dot(u);
        along.push_back(t);
        across.push_back((p - mean - t * u).norm());
      }
      s.radius = std::max(0.01, quantile(across, fit.radius_quantile));
      const double lo = quantile(along, 0.05) + s.radius, hi = quantile(along, 0.95) - s.radius;
      if (hi > lo) {
        s.a = mean + lo * u;
        s.b = mean + hi * u;
      } else {
        s.a = s.b = mean;
      }
    }
    const double length = (s.b - s.a).norm();
    s.mass = fit.density * 3.14159265358979323846 * s.radius * s.radius * (length + 4.0 / 3.0 * s.radius);
    if ((j == kLeftWristJoint || j == kRightWristJoint) && fit.box_hands && P.size() >= 4) {
      fit_box(P, fit.box_quantile, s);
      s.mass = fit.density * s.box_size.prod();
    }
    spec.segments.push_back(s);
  }
  // The capsules cover the body only roughly (they leave out what lies beyond their radius): the masses are scaled
  // so that they add up to the body mesh's own volume at body density, shared as the capsules' volumes are.
  double volume = 0;
  for (size_t f = 0; f + 2 < model.faces.size(); f += 3) {
    const auto vertex = [&](int32_t i) {
      return Eigen::Vector3d(rest.vertices.at(0, i, 0), rest.vertices.at(0, i, 1), rest.vertices.at(0, i, 2));
    };
    volume += vertex(model.faces[f]).dot(vertex(model.faces[f + 1]).cross(vertex(model.faces[f + 2]))) / 6;
  }
  const double capsules = spec.total_mass();
  if (volume > 0 && capsules > 0)
    for (physics::SegmentSpec& s : spec.segments) s.mass *= fit.density * volume / capsules;
  return spec;
}

}  // namespace stacom::stability
