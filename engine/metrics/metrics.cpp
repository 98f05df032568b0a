// engine/metrics/metrics.cpp — the metric functions of metrics.h. Every loop skips invalid frames before
// it reads anything of that frame, which is what keeps padding out of every metric.
#include "engine/metrics/metrics.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include <nlohmann/json.hpp>

#include "engine/geometry/sampling.h"
#include "engine/random.h"

namespace stacom::metrics {

using geometry::Vec3;

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

double ratio(int64_t num, int64_t den) { return den > 0 ? double(num) / double(den) : kNaN; }

Vec3 point_at(const float* points, int64_t i) { return {points[i * 3], points[i * 3 + 1], points[i * 3 + 2]}; }

// The object's box grown by `margin` on every side: a point outside it is farther than `margin` from the
// surface (and outside the object), so the BVH query can be skipped.
struct GrownBox {
  Vec3 lo, hi;
  GrownBox(const geometry::TriMesh& mesh, double margin) {
    const geometry::Aabb b = geometry::bounding_box(mesh.vertices);
    lo = b.lo - Vec3{margin, margin, margin};
    hi = b.hi + Vec3{margin, margin, margin};
  }
  bool contains(const Vec3& p) const {
    return p.x >= lo.x && p.y >= lo.y && p.z >= lo.z && p.x <= hi.x && p.y <= hi.y && p.z <= hi.z;
  }
};

void require_non_negative(int64_t frames, int64_t n, const char* what) {
  if (frames < 0 || n < 0) throw std::invalid_argument(std::string(what) + ": negative frame or point count");
}

}  // namespace

double MeanAccumulator::mean() const { return count > 0 ? sum / double(count) : kNaN; }

// ---------------------------------------------------------------------------------------------
std::vector<int32_t> vertices_of_joints(const body::BodyModel& model, const std::vector<int>& joints) {
  std::vector<uint8_t> wanted(size_t(model.num_joints), 0);
  for (int j : joints) {
    if (j < 0 || j >= model.num_joints) throw std::invalid_argument("vertices_of_joints: joint out of range");
    wanted[size_t(j)] = 1;
  }
  std::vector<int32_t> out;
  const int J = model.num_joints;
  for (int v = 0; v < model.num_vertices; ++v) {
    const float* w = &model.weights[size_t(v) * size_t(J)];  // weights: (V, J)
    int best = 0;
    for (int j = 1; j < J; ++j)
      if (w[j] > w[best]) best = j;
    if (wanted[size_t(best)]) out.push_back(v);
  }
  return out;
}

std::vector<int> hand_joints(int hand) {
  if (hand != 0 && hand != 1) throw std::invalid_argument("hand_joints: hand must be 0 (left) or 1 (right)");
  // SMPL-X: left_wrist 20, left fingers 25–39; right_wrist 21, right fingers 40–54.
  std::vector<int> j = {hand == 0 ? 20 : 21};
  const int first = hand == 0 ? 25 : 40;
  for (int k = 0; k < 15; ++k) j.push_back(first + k);
  return j;
}

std::vector<int> foot_joints(int foot) {
  if (foot != 0 && foot != 1) throw std::invalid_argument("foot_joints: foot must be 0 (left) or 1 (right)");
  return foot == 0 ? std::vector<int>{7, 10} : std::vector<int>{8, 11};  // ankle, foot (toe base)
}

Vec3 world_to_object(const float* pose, const Vec3& p) {
  const Vec3 d{p.x - pose[3], p.y - pose[7], p.z - pose[11]};
  return {pose[0] * d.x + pose[4] * d.y + pose[8] * d.z,  // Rᵀ·d: column 0 of R
          pose[1] * d.x + pose[5] * d.y + pose[9] * d.z, pose[2] * d.x + pose[6] * d.y + pose[10] * d.z};
}

Vec3 object_to_world(const float* pose, const Vec3& p) {
  return {pose[0] * p.x + pose[1] * p.y + pose[2] * p.z + pose[3],
          pose[4] * p.x + pose[5] * p.y + pose[6] * p.z + pose[7],
          pose[8] * p.x + pose[9] * p.y + pose[10] * p.z + pose[11]};
}

// ---------------------------------------------------------------------------------------------
std::vector<uint8_t> surface_contact(const geometry::MeshDistance& object, const float* object_poses,
                                     const float* points, int64_t frames, int64_t n, const uint8_t* valid,
                                     double threshold) {
  require_non_negative(frames, n, "surface_contact");
  const GrownBox box(object.mesh(), threshold);
  std::vector<uint8_t> touching(size_t(frames), 0);
  for (int64_t t = 0; t < frames; ++t) {
    if (!valid[t]) continue;
    const float* pose = object_poses + t * 16;
    for (int64_t i = 0; i < n; ++i) {
      const Vec3 q = world_to_object(pose, point_at(points, t * n + i));
      if (!box.contains(q)) continue;
      if (object.unsigned_distance(q) <= threshold) {
        touching[size_t(t)] = 1;
        break;  // one vertex is enough
      }
    }
  }
  return touching;
}

double ContactCounts::accuracy() const { return ratio(true_positive + true_negative, total()); }
double ContactCounts::precision() const { return ratio(true_positive, true_positive + false_positive); }
double ContactCounts::recall() const { return ratio(true_positive, true_positive + false_negative); }
double ContactCounts::f1() const {
  return ratio(2 * true_positive, 2 * true_positive + false_positive + false_negative);
}

void count_contacts(const uint8_t* predicted, const uint8_t* truth, const uint8_t* valid, int64_t frames,
                    ContactCounts& c) {
  for (int64_t t = 0; t < frames; ++t) {
    if (!valid[t]) continue;
    const bool p = predicted[t] != 0, g = truth[t] != 0;
    if (p && g)
      ++c.true_positive;
    else if (p)
      ++c.false_positive;
    else if (g)
      ++c.false_negative;
    else
      ++c.true_negative;
  }
}

// ---------------------------------------------------------------------------------------------
double PenetrationStats::deep_frame_share() const { return ratio(deep_frames, frames); }

void add_penetration(const geometry::MeshDistance& object, const float* object_poses, const float* vertices,
                     int64_t frames, int64_t n, const uint8_t* valid, PenetrationStats& stats, double deep_threshold) {
  require_non_negative(frames, n, "add_penetration");
  // Only vertices inside the object's box can be inside the object: gather those (object frame) with their
  // frame, then one parallel batch of signed distances (each query computed alone: thread-count independent).
  const GrownBox box(object.mesh(), 0.0);
  std::vector<float> queries;     // queries: (Q, 3) object frame
  std::vector<int64_t> frame_of;  // (Q,)
  for (int64_t t = 0; t < frames; ++t) {
    if (!valid[t]) continue;
    ++stats.frames;
    stats.vertices_seen += n;
    const float* pose = object_poses + t * 16;
    for (int64_t i = 0; i < n; ++i) {
      const Vec3 q = world_to_object(pose, point_at(vertices, t * n + i));
      if (!box.contains(q)) continue;
      queries.insert(queries.end(), {float(q.x), float(q.y), float(q.z)});
      frame_of.push_back(t);
    }
  }
  const int64_t count = int64_t(frame_of.size());
  std::vector<float> signed_distance(static_cast<size_t>(count));  // (Q,) negative inside
  object.signed_distances(queries.data(), count, signed_distance.data());
  int64_t last_deep_frame = -1;  // queries are in frame order: count each deep frame once
  for (int64_t k = 0; k < count; ++k) {
    if (signed_distance[size_t(k)] >= 0.f) continue;
    const double depth = -double(signed_distance[size_t(k)]);
    stats.depth.add(depth);
    stats.max_depth = std::max(stats.max_depth, depth);
    if (depth > deep_threshold && frame_of[size_t(k)] != last_deep_frame) {
      ++stats.deep_frames;
      last_deep_frame = frame_of[size_t(k)];
    }
  }
}

// ---------------------------------------------------------------------------------------------
std::vector<Vec3> object_keypoints(const geometry::TriMesh& mesh, uint64_t seed, int64_t pool) {
  if (pool < kObjectFpsKeypoints) throw std::invalid_argument("object_keypoints: pool smaller than 16 points");
  std::vector<Vec3> out;
  const geometry::Aabb b = geometry::bounding_box(mesh.vertices);
  for (int i = 0; i < 8; ++i)
    out.push_back({(i & 1) ? b.hi.x : b.lo.x, (i & 2) ? b.hi.y : b.lo.y, (i & 4) ? b.hi.z : b.lo.z});
  Rng rng(seed);
  const geometry::SurfaceSamples samples = geometry::sample_surface(mesh, pool, rng);
  const std::vector<int64_t> chosen = geometry::farthest_point_sampling(samples.points, kObjectFpsKeypoints, 0);
  for (int64_t i : chosen) out.push_back(point_at(samples.points.data(), i));
  return out;
}

std::vector<float> interaction_distance_field(const float* limb_points, const std::vector<Vec3>& keypoints,
                                              const float* object_poses, int64_t frames, const uint8_t* valid) {
  if (keypoints.size() != size_t(kObjectKeypoints))
    throw std::invalid_argument("interaction_distance_field: expected 24 object keypoints");
  std::vector<float> field(size_t(frames) * kUpperLimbPoints * kObjectKeypoints, 0.f);  // (T, 8, 24)
  for (int64_t t = 0; t < frames; ++t) {
    if (!valid[t]) continue;
    Vec3 world[kObjectKeypoints];
    for (int k = 0; k < kObjectKeypoints; ++k) world[k] = object_to_world(object_poses + t * 16, keypoints[size_t(k)]);
    for (int i = 0; i < kUpperLimbPoints; ++i) {
      const Vec3 p = point_at(limb_points, t * kUpperLimbPoints + i);
      for (int k = 0; k < kObjectKeypoints; ++k)
        field[size_t((t * kUpperLimbPoints + i) * kObjectKeypoints + k)] = float(geometry::norm(p - world[k]));
    }
  }
  return field;
}

void add_field_error(const float* a, const float* b, int64_t frames, const uint8_t* valid, MeanAccumulator& out) {
  constexpr int64_t per_frame = kUpperLimbPoints * kObjectKeypoints;
  for (int64_t t = 0; t < frames; ++t) {
    if (!valid[t]) continue;
    for (int64_t e = t * per_frame; e < (t + 1) * per_frame; ++e) {
      const double d = double(a[e]) - double(b[e]);
      out.add(d * d);
    }
  }
}

// ---------------------------------------------------------------------------------------------
void add_hand_drift(const float* hand_points, int64_t frames, int64_t n, const float* contact_points,
                    const uint8_t* in_contact, const uint8_t* valid, MeanAccumulator& out) {
  require_non_negative(frames, n, "add_hand_drift");
  if (n == 0) return;
  for (int64_t t = 0; t < frames; ++t) {
    if (!valid[t] || !in_contact[t]) continue;
    const Vec3 c = point_at(contact_points, t);
    double nearest = std::numeric_limits<double>::infinity();
    for (int64_t i = 0; i < n; ++i) nearest = std::min(nearest, geometry::norm(point_at(hand_points, t * n + i) - c));
    out.add(nearest);
  }
}

// ---------------------------------------------------------------------------------------------
void add_foot_sliding(const float* foot_points, int64_t frames, int64_t n, const uint8_t* valid, MeanAccumulator& out,
                      const FootSlidingOptions& o) {
  require_non_negative(frames, n, "add_foot_sliding");
  if (n == 0) return;
  auto height = [&](int64_t t, int64_t i) { return double(foot_points[(t * n + i) * 3 + 1]) - o.floor_height; };
  auto planted = [&](int64_t t) {
    double lowest = std::numeric_limits<double>::infinity();
    for (int64_t i = 0; i < n; ++i) lowest = std::min(lowest, height(t, i));
    return lowest <= o.floor_distance;
  };
  for (int64_t t = 0; t + 1 < frames; ++t) {
    if (!valid[t] || !valid[t + 1] || !planted(t) || !planted(t + 1)) continue;
    double moved = 0;
    int64_t sole = 0;
    for (int64_t i = 0; i < n; ++i) {
      if (height(t, i) > o.floor_distance) continue;
      const float* a = foot_points + (t * n + i) * 3;
      const float* b = foot_points + ((t + 1) * n + i) * 3;
      moved += std::hypot(double(b[0]) - a[0], double(b[2]) - a[2]);  // XZ: horizontal with Y up
      ++sole;
    }
    out.add(moved / double(sole) * o.fps);  // sole ≥ 1: the lowest vertex is on the floor
  }
}

// ---------------------------------------------------------------------------------------------
double diversity(const float* joints, int64_t samples, int64_t persons, int64_t frames, int64_t joints_per_body,
                 const uint8_t* valid, int64_t joints_used) {
  if (joints_used < 1 || joints_used > joints_per_body)
    throw std::invalid_argument("diversity: joints_used must be in [1, joints per body]");
  if (samples < 2) return kNaN;
  const int64_t per_sample = persons * frames * joints_per_body * 3;
  MeanAccumulator pairs;
  for (int64_t i = 0; i < samples; ++i)
    for (int64_t j = i + 1; j < samples; ++j) {
      MeanAccumulator d;
      for (int64_t p = 0; p < persons; ++p)
        for (int64_t t = 0; t < frames; ++t) {
          if (!valid[t]) continue;
          const int64_t base = (p * frames + t) * joints_per_body * 3;  // (P, T, J, 3) within a sample
          for (int64_t k = 0; k < joints_used; ++k) {
            const float* a = joints + i * per_sample + base + k * 3;
            const float* b = joints + j * per_sample + base + k * 3;
            d.add(std::sqrt(double(a[0] - b[0]) * (a[0] - b[0]) + double(a[1] - b[1]) * (a[1] - b[1]) +
                            double(a[2] - b[2]) * (a[2] - b[2])));
          }
        }
      if (d.count == 0) return kNaN;  // no valid frame
      pairs.add(d.mean());
    }
  return pairs.mean();
}

// ---------------------------------------------------------------------------------------------
// Joins
// ---------------------------------------------------------------------------------------------
namespace {

double median_of(std::vector<double> v) {
  if (v.empty()) return std::numeric_limits<double>::quiet_NaN();
  const size_t m = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + std::ptrdiff_t(m), v.end());
  if (v.size() % 2) return v[m];
  const double upper = v[m];
  return 0.5 * (upper + *std::max_element(v.begin(), v.begin() + std::ptrdiff_t(m)));
}

}  // namespace

std::vector<JoinMeasure> join_ratios(const float* joints, int64_t samples, int64_t persons, int64_t frames,
                                     int64_t joints_per_body, const uint8_t* valid, int64_t joints_used,
                                     const std::vector<JoinSpan>& joins) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const int64_t J = std::min(joints_used, joints_per_body);
  std::vector<JoinMeasure> out;
  for (const JoinSpan& j : joins) out.push_back({j, nan, nan});
  if (frames < 3 || J < 1) return out;
  const auto ok = [&](int64_t t) { return t >= 0 && t < frames && (!valid || valid[t]); };
  std::vector<uint8_t> transition(size_t(frames), 0);  // frames whose d or a a join's ratio reads
  for (const JoinSpan& j : joins)
    for (int64_t t = std::max<int64_t>(j.first - 1, 0); t <= std::min(j.last, frames - 1); ++t) transition[size_t(t)] = 1;
  for (int64_t s = 0; s < samples; ++s) {
    std::vector<double> d(size_t(frames), nan), a(size_t(frames), nan);
    for (int64_t t = 0; t < frames; ++t) {
      double sum_d = 0, sum_a = 0;
      for (int64_t p = 0; p < persons; ++p)
        for (int64_t k = 0; k < J; ++k) {
          const auto x = [&](int64_t f, int c) {
            return double(joints[((((s * persons + p) * frames + f) * joints_per_body + k) * 3) + c]);
          };
          double dd = 0, aa = 0;
          for (int c = 0; c < 3; ++c) {
            if (t >= 1) dd += (x(t, c) - x(t - 1, c)) * (x(t, c) - x(t - 1, c));
            if (t >= 1 && t + 1 < frames) {
              const double acc = x(t + 1, c) - 2 * x(t, c) + x(t - 1, c);
              aa += acc * acc;
            }
          }
          sum_d += std::sqrt(dd);
          sum_a += std::sqrt(aa);
        }
      const double n = double(persons * J);
      if (ok(t) && ok(t - 1)) d[size_t(t)] = sum_d / n;
      if (ok(t) && ok(t - 1) && ok(t + 1)) a[size_t(t)] = sum_a / n;
    }
    // The largest value of v over [begin, end), NaN when a frame there has none.
    const auto largest = [&](const std::vector<double>& v, int64_t begin, int64_t end) {
      double worst = -1;
      for (int64_t t = begin; t < end; ++t) {
        if (t < 0 || t >= frames || std::isnan(v[size_t(t)])) return nan;
        worst = std::max(worst, v[size_t(t)]);
      }
      return worst;
    };
    // The reference: the median, over every stretch of n frames inside windows within [begin, end), of its largest
    // value.
    const auto inside_reference = [&](const std::vector<double>& v, int64_t n, int64_t begin, int64_t end) {
      std::vector<double> maxima;
      for (int64_t u = std::max<int64_t>(begin, 0); u + n <= std::min(end, frames); ++u) {
        bool inside = true;
        for (int64_t t = u; t < u + n && inside; ++t) inside = !transition[size_t(t)];
        const double m = inside ? largest(v, u, u + n) : nan;
        if (!std::isnan(m)) maxima.push_back(m);
      }
      return median_of(maxima);
    };
    for (JoinMeasure& m : out) {
      const int64_t first = std::max<int64_t>(m.span.first, 1), last = std::min(m.span.last, frames - 2);
      if (last < first) continue;
      const double worst_d = largest(d, first, last + 1), worst_a = largest(a, first - 1, last + 1);
      const bool whole = m.span.context_begin == 0 && m.span.context_end == 0;
      const int64_t begin = whole ? 0 : m.span.context_begin, end = whole ? frames : m.span.context_end;
      const double ref_d = inside_reference(d, last - first + 1, begin, end),
                   ref_a = inside_reference(a, last - first + 2, begin, end);
      const double rd = ref_d > 0 ? worst_d / ref_d : nan, ra = ref_a > 0 ? worst_a / ref_a : nan;
      if (!std::isnan(rd)) m.position_ratio = std::isnan(m.position_ratio) ? rd : std::max(m.position_ratio, rd);
      if (!std::isnan(ra)) m.velocity_ratio = std::isnan(m.velocity_ratio) ? ra : std::max(m.velocity_ratio, ra);
    }
  }
  return out;
}

std::vector<JoinSpan> window_joins(const std::string& meta_json, int64_t frames) {
  const nlohmann::json meta = nlohmann::json::parse(meta_json, nullptr, false);
  if (meta.is_discarded() || !meta.is_object() || !meta.contains("windows")) return {};
  const nlohmann::json& w = meta["windows"];
  const auto bad = [](const std::string& what) { return std::invalid_argument("meta windows: " + what); };
  if (!w.is_object() || !w.contains("starts") || !w["starts"].is_array() || !w.value("length", nlohmann::json()).is_number_integer() ||
      !w.value("overlap", nlohmann::json()).is_number_integer() || !w.value("held", nlohmann::json()).is_number_integer())
    throw bad("expected {starts: [...], length, overlap, held} integers");
  const int64_t length = w["length"].get<int64_t>(), blend = w["overlap"].get<int64_t>() - w["held"].get<int64_t>();
  std::vector<int64_t> starts;
  for (const nlohmann::json& s : w["starts"]) {
    if (!s.is_number_integer()) throw bad("starts: expected integers");
    starts.push_back(s.get<int64_t>());
  }
  if (length < 1 || blend < 0) throw bad("length must be >= 1 and held <= overlap");
  std::vector<JoinSpan> joins;
  for (size_t i = 1; i < starts.size(); ++i) {
    const int64_t previous_end = starts[i - 1] + length;
    if (starts[i] <= starts[i - 1] || starts[i] >= previous_end || previous_end > frames)
      throw bad("starts must increase, overlap and lie inside the " + std::to_string(frames) + " frames");
    const int64_t shared = previous_end - starts[i];
    joins.push_back({starts[i] + shared - std::min(blend, shared), previous_end, starts[i - 1],
                     std::min(starts[i] + length, frames)});
  }
  return joins;
}

}  // namespace stacom::metrics
