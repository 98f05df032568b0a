// engine/synth/baseline.cpp — a given object and trajectory through the generator (see baseline.h).
#include "engine/synth/baseline.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

#include "engine/errors.h"
#include "engine/geometry/mesh_distance.h"

namespace stacom::synth {

namespace {

constexpr int64_t kHoldMargin = 8;       // frames held before the object leaves its rest and after it settles
constexpr double kMovedDistance = 0.01;  // m: the object has left its rest pose ...
constexpr double kMovedAngle = 0.03;     // ... or turned this far (rad)
constexpr int64_t kWindow = 15;          // frames over which speed and turn rate are limited (0.5 s)

struct Pose {
  Mat3 R;
  Vec3 t;
};
Pose pose_at(const Tensor& poses, int64_t f) {
  const float* m = poses.data() + f * 16;
  Pose p;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) p.R.m[size_t(r * 3 + c)] = m[r * 4 + c];
    p.t[r] = m[r * 4 + 3];
  }
  return p;
}
double angle_between(const Mat3& a, const Mat3& b) {
  const Mat3 d = a.transposed() * b;
  return std::acos(std::clamp((d.m[0] + d.m[4] + d.m[8] - 1) / 2, -1.0, 1.0));
}
Vec3 horizontal(const Vec3& v) { return {v.x, 0, v.z}; }

void check_finite(const Tensor& t, const std::string& what) {
  for (int64_t i = 0; i < t.numel(); ++i)
    if (!std::isfinite(t.data()[i]))
      throw InputError(what + ": a value is not finite (element " + std::to_string(i) + ")");
}

// The trajectory's speed and turn rate against what two people can do, over windows of kWindow frames (a capture
// glitch of a frame or two is followed, with a warning, not refused).
void check_trajectory(const Tensor& poses, std::vector<std::string>& warnings) {
  const int64_t T = poses.dim(0);
  char line[240];
  for (int64_t f = 0; f + 1 < T; ++f) {
    const int64_t g = std::min(T - 1, f + kWindow);
    const Pose a = pose_at(poses, f), b = pose_at(poses, g);
    const double seconds = double(g - f) / kFps;
    const double speed = geometry::norm(b.t - a.t) / seconds, turn = angle_between(a.R, b.R) / seconds;
    if (speed > kMaxGivenSpeed || turn > kMaxGivenTurnRate) {
      std::snprintf(line, sizeof line,
                    "--obj-traj: the object moves %.2f m/s and turns %.2f rad/s over frames %lld to %lld (two people "
                    "carry at most %.1f m/s and %.2f rad/s)",
                    speed, turn, static_cast<long long>(f), static_cast<long long>(g), kMaxGivenSpeed,
                    kMaxGivenTurnRate);
      throw InputError(line);
    }
  }
  int64_t worst = -1;
  double jump = 0;
  for (int64_t f = 0; f + 1 < T; ++f) {
    const double d = geometry::norm(pose_at(poses, f + 1).t - pose_at(poses, f).t);
    if (d * kFps > kMaxGivenSpeed && d > jump) jump = d, worst = f;
  }
  if (worst >= 0) {
    std::snprintf(line, sizeof line,
                  "--obj-traj: the object jumps %.3f m between frames %lld and %lld (%.1f m/s, a capture glitch?); "
                  "the people follow it",
                  jump, static_cast<long long>(worst), static_cast<long long>(worst + 1), jump * kFps);
    warnings.push_back(line);
  }
}

// Frames (T) where the object is away from its first or its last pose, or off the floor.
std::vector<uint8_t> moved_frames(const Tensor& poses, const geometry::TriMesh& mesh) {
  const int64_t T = poses.dim(0);
  const Pose first = pose_at(poses, 0), last = pose_at(poses, T - 1);
  std::vector<double> bottom(static_cast<size_t>(T));
  for (int64_t f = 0; f < T; ++f) {
    const Pose p = pose_at(poses, f);
    double lo = std::numeric_limits<double>::infinity();
    for (const Vec3& v : mesh.vertices) lo = std::min(lo, (p.R * v + p.t).y);
    bottom[size_t(f)] = lo;
  }
  const double floor = *std::min_element(bottom.begin(), bottom.end());
  std::vector<uint8_t> moved(static_cast<size_t>(T));
  for (int64_t f = 0; f < T; ++f) {
    const Pose p = pose_at(poses, f);
    const bool from_first = geometry::norm(p.t - first.t) > kMovedDistance || angle_between(p.R, first.R) > kMovedAngle;
    const bool from_last = geometry::norm(p.t - last.t) > kMovedDistance || angle_between(p.R, last.R) > kMovedAngle;
    moved[size_t(f)] = (from_first && from_last) || bottom[size_t(f)] > floor + 0.03 ? 1 : 0;
  }
  return moved;
}

}  // namespace

Sequence baseline_sequence(const body::BodyModel& body, const BaselineInput& in, uint64_t seed,
                           const SequenceOptions& options) {
  if (in.poses.empty() || in.poses.ndim() != 3 || in.poses.dim(1) != 4 || in.poses.dim(2) != 4)
    throw InputError("--obj-traj: expected poses (T, 4, 4)");
  const int64_t T = in.poses.dim(0);
  if (T < 2) throw InputError("--obj-traj: expected at least 2 frames, got " + std::to_string(T));
  check_finite(in.poses, "--obj-traj");
  for (const Vec3& v : in.mesh.vertices)
    if (!std::isfinite(v.x) || !std::isfinite(v.y) || !std::isfinite(v.z))
      throw InputError("--obj-mesh: a vertex is not finite");
  const bool have_contacts = !in.contact_valid.empty() || !in.contact_points.empty();
  if (have_contacts) {
    if (in.contact_points.empty() || in.contact_valid.empty() || in.contact_points.ndim() != 4 ||
        in.contact_points.dim(0) != T || in.contact_valid.ndim() != 3 || in.contact_valid.dim(0) != T)
      throw InputError("--contacts-file: expected points (T, 2, 2, 3) and valid (T, 2, 2) with T = " +
                       std::to_string(T) + ", the trajectory's frames");
    check_finite(in.contact_points, "--contacts-file points");
    check_finite(in.contact_valid, "--contacts-file valid");
  }
  std::vector<std::string> warnings;
  check_trajectory(in.poses, warnings);

  // The hold schedule per person and hand.
  std::array<ContactSchedule, 2> schedules;
  if (have_contacts) {
    for (int p = 0; p < 2; ++p) {
      schedules[size_t(p)].resize(static_cast<size_t>(T));
      for (int64_t f = 0; f < T; ++f)
        for (int h = 0; h < 2; ++h) schedules[size_t(p)][size_t(f)][size_t(h)] = in.contact_valid.at(f, p, h) > 0.5f;
    }
  } else {
    const std::vector<uint8_t> moved = moved_frames(in.poses, in.mesh);
    const auto first = std::find(moved.begin(), moved.end(), 1);
    if (first == moved.end())
      throw InputError(
          "--obj-traj: the object never leaves its rest pose: there is nothing to carry "
          "(give --contacts-file to say when it is held)");
    const int64_t begin = std::max<int64_t>(0, (first - moved.begin()) - kHoldMargin);
    const int64_t end =
        std::min<int64_t>(T, T - (std::find(moved.rbegin(), moved.rend(), 1) - moved.rbegin()) + kHoldMargin);
    for (int p = 0; p < 2; ++p) {
      schedules[size_t(p)].assign(static_cast<size_t>(T), {0, 0});
      for (int64_t f = begin; f < end; ++f) schedules[size_t(p)][size_t(f)] = {1, 1};
    }
  }
  int64_t reference = T;
  for (int p = 0; p < 2; ++p) {
    int64_t first = T;
    for (int64_t f = 0; f < T && first == T; ++f)
      if (schedules[size_t(p)][size_t(f)][0] || schedules[size_t(p)][size_t(f)][1]) first = f;
    if (first == T) throw InputError("--contacts-file: person " + std::to_string(p) + " never holds the object");
    reference = std::min(reference, first);
  }
  for (int64_t f = 0; f < T; ++f) {
    const double height = pose_at(in.poses, f).t.y;
    const auto& a = schedules[0][size_t(f)];
    const auto& b = schedules[1][size_t(f)];
    if ((a[0] || a[1] || b[0] || b[1]) && height > kMaxHoldHeight)
      throw InputError("--obj-traj: the object is held " + std::to_string(height) + " m above the floor at frame " +
                       std::to_string(f) + ", out of reach (at most " + std::to_string(kMaxHoldHeight) + " m)");
  }

  // Per person, the mean object-frame point of their held contacts (the contacts file's).
  const Pose ref = pose_at(in.poses, reference);
  std::array<std::array<Vec3, 2>, 2> held{};  // object frame, [person][hand]
  std::array<std::array<int, 2>, 2> held_frames{};
  if (have_contacts)
    for (int64_t f = 0; f < T; ++f) {
      const Pose pf = pose_at(in.poses, f);
      for (int p = 0; p < 2; ++p)
        for (int h = 0; h < 2; ++h)
          if (schedules[size_t(p)][size_t(f)][size_t(h)]) {
            const Vec3 w{in.contact_points.at(f, p, h, 0), in.contact_points.at(f, p, h, 1),
                         in.contact_points.at(f, p, h, 2)};
            held[size_t(p)][size_t(h)] = held[size_t(p)][size_t(h)] + pf.R.transposed() * (w - pf.t);
            ++held_frames[size_t(p)][size_t(h)];
          }
    }
  for (int p = 0; p < 2; ++p)
    for (int h = 0; h < 2; ++h)
      if (held_frames[size_t(p)][size_t(h)] > 0)
        held[size_t(p)][size_t(h)] = (1.0 / held_frames[size_t(p)][size_t(h)]) * held[size_t(p)][size_t(h)];

  // The carrying axis in the world at the reference frame: person 1 → person 0, else the longer horizontal side.
  Vec3 axis{0, 0, 0};
  if (have_contacts) {
    std::array<Vec3, 2> mid{};
    for (int p = 0; p < 2; ++p) {
      int n = 0;
      for (int h = 0; h < 2; ++h)
        if (held_frames[size_t(p)][size_t(h)] > 0) mid[size_t(p)] = mid[size_t(p)] + held[size_t(p)][size_t(h)], ++n;
      mid[size_t(p)] = (1.0 / n) * mid[size_t(p)];
    }
    axis = horizontal(ref.R * (mid[0] - mid[1]));
  }
  if (geometry::norm(axis) < 1e-3) {
    const Vec3 size = geometry::bounding_box(in.mesh.vertices).extent();
    double best = -1;
    for (int c = 0; c < 3; ++c) {  // the object axes lying most nearly flat at the reference frame: the longer
      Vec3 e{0, 0, 0};
      e[c] = 1;
      const Vec3 w = ref.R * e;
      const double flat = std::sqrt(w.x * w.x + w.z * w.z), score = size[c] * (flat > 0.7 ? 1.0 : 0.0);
      if (score > best) best = score, axis = horizontal(w);
    }
  }
  if (geometry::norm(axis) < 1e-6) throw InputError("--obj-traj: the object has no horizontal side to carry it by");
  axis = normalized(axis);

  // The canonical frame: at the reference frame, x along the axis, y up; the mesh centred on its bounding box.
  const Mat3 yaw = Mat3::axis_angle({0, 1, 0}, std::atan2(-axis.z, axis.x));
  const Mat3 A = yaw.transposed() * ref.R;  // given object frame → canonical orientation
  geometry::TriMesh canonical = in.mesh;
  for (Vec3& v : canonical.vertices) v = A * v;
  Sequence q;
  try {
    q.object = mesh_object(canonical, in.name);
  } catch (const std::invalid_argument& e) {
    throw InputError(std::string("--obj-mesh: ") + e.what());
  }
  const geometry::Aabb box = geometry::bounding_box(canonical.vertices);
  const Vec3 centre = 0.5 * (box.lo + box.hi);  // canonical = q.object.mesh + centre
  const Mat3 At = A.transposed();
  q.poses = Tensor({T, 4, 4});
  for (int64_t f = 0; f < T; ++f) {
    const Pose pf = pose_at(in.poses, f);
    const Mat3 R = pf.R * At;
    const Vec3 t = pf.R * (At * centre) + pf.t;
    float* m = q.poses.data() + f * 16;
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) m[r * 4 + c] = float(R.m[size_t(r * 3 + c)]);
      m[r * 4 + 3] = float(t[r]);
    }
    m[15] = 1;
  }
  const auto to_canonical = [&](const Vec3& given) { return A * given - centre; };

  q.plan.frames = T;
  q.plan.grasp = reference;
  Rng rng(seed ^ 0x626173656C696E65ull, 0);  // "baseline"
  const geometry::MeshDistance surface(q.object.mesh);
  q.arrangement = arrange_carriers(q.object, surface, rng);
  bool all_given = have_contacts;
  for (int p = 0; p < 2; ++p)
    for (int h = 0; h < 2; ++h) all_given = all_given && held_frames[size_t(p)][size_t(h)] > 0;
  if (!q.arrangement.rejected.empty()) {
    if (!all_given) {
      q.rejected = q.arrangement.rejected;
      return q;
    }
    q.arrangement = Arrangement{};  // the file gives every hand: the default standoffs
    q.arrangement.people[1].end = -1;
    for (Carrier& c : q.arrangement.people)
      c.half_length = q.object.extent.x / 2, c.half_height = q.object.extent.y / 2;
  }
  for (int p = 0; p < 2; ++p)
    for (int h = 0; h < 2; ++h)
      if (held_frames[size_t(p)][size_t(h)] > 0)
        q.arrangement.people[size_t(p)].hands[size_t(h)] =
            grasp_on_surface(q.object, surface, to_canonical(held[size_t(p)][size_t(h)]));
  solve_sequence(body, q, surface, schedules, rng, options);
  q.warnings.insert(q.warnings.end(), warnings.begin(), warnings.end());
  std::copy(in.poses.data(), in.poses.data() + T * 16, q.motion.object_poses.begin());
  return q;
}

}  // namespace stacom::synth
