// engine/synth/dataset.cpp — the candidates of a job and the files of a sequence (see dataset.h).
#include "engine/synth/dataset.h"

#include <cstdio>
#include <filesystem>

#include "engine/errors.h"
#include "engine/geometry/sampling.h"
#include "engine/output/atomic_file.h"
#include "engine/random.h"
#include "weights_format/npy.h"

namespace stacom::synth {

namespace fs = std::filesystem;

namespace {

constexpr int64_t kAffordanceSamples = 1024;

// The plan's phases as [{"phase", "begin", "end"}] (frames [begin, end)), empty phases left out.
nlohmann::json phases_json(const CarryPlan& p) {
  const int64_t bounds[] = {0, p.grasp, p.lift_begin, p.lift_end, p.lower_begin, p.lower_end, p.release, p.frames};
  nlohmann::json phases = nlohmann::json::array();
  for (int k = 0; k < 7; ++k)
    if (bounds[k + 1] > bounds[k])
      phases.push_back({{"phase", phase_name(Phase(k))}, {"begin", bounds[k]}, {"end", bounds[k + 1]}});
  return phases;
}

std::string sequence_id(const DatasetJob& job, const Candidate& c) {
  char id[64];
  std::snprintf(id, sizeof id, "%s-%06lld", split_name(job.split), static_cast<long long>(c.number));
  return id;
}

}  // namespace

nlohmann::json quality_json(const Quality& q) {
  return {{"reach_gap_m", q.reach_gap},
          {"hand_drift_max_m", q.hand_drift_max},
          {"hand_drift_mean_m", q.hand_drift_mean},
          {"hand_penetration_max_m", q.hand_penetration_max},
          {"body_penetration_max_m", q.body_penetration_max},
          {"floor_penetration_max_m", q.floor_penetration_max},
          {"foot_sliding_m_per_s", q.foot_sliding},
          {"limb_clearance_min_m", q.body_gap_min},
          {"joint_limit_excess_rad", q.joint_limit_worst},
          {"joint_acceleration_max_m_per_s2", q.joint_acceleration_max}};
}

std::vector<Candidate> job_candidates(const DatasetJob& job) {
  std::vector<Candidate> out;
  int64_t object_index = 0;
  for (int64_t number = 0; number < job.count; ++number) {
    while (split_of(object_index) != job.split) ++object_index;
    if (number % job.shards == job.shard) out.push_back({number, object_index, MotionType(number % kMotionTypes)});
    ++object_index;
  }
  return out;
}

std::string obj_text(const geometry::TriMesh& mesh) {
  std::string s = "# stacom synth object (metres, object frame, Y up)\n";
  char line[128];
  for (const auto& v : mesh.vertices) {
    std::snprintf(line, sizeof line, "v %.9g %.9g %.9g\n", v.x, v.y, v.z);
    s += line;
  }
  for (const auto& f : mesh.faces) {
    std::snprintf(line, sizeof line, "f %d %d %d\n", f[0] + 1, f[1] + 1, f[2] + 1);
    s += line;
  }
  return s;
}

nlohmann::json rejected_entry(const Sequence& q, const DatasetJob& job, const Candidate& c) {
  return {{"id", sequence_id(job, c)},
          {"candidate", c.number},
          {"object", q.object.id},
          {"object_kind", kind_name(q.object.kind)},
          {"object_extent_m", {q.object.extent.x, q.object.extent.y, q.object.extent.z}},
          {"object_mass_kg", q.object.mass},
          {"split", split_name(job.split)},
          {"seed", job.seed},
          {"motion_type", motion_type_name(c.type)},
          {"written", false},
          {"rejected", q.rejected},
          {"quality", quality_json(q.quality)}};
}

nlohmann::json write_sequence(const std::string& dir, const Sequence& q, const DatasetJob& job, const Candidate& c) {
  const std::string id = sequence_id(job, c);
  try {
    fs::create_directories(fs::path(dir) / "objects");
    const std::string mesh_path = (fs::path(dir) / "objects" / (q.object.id + ".obj")).string();
    if (!fs::exists(mesh_path)) {
      const std::string text = obj_text(q.object.mesh);
      output::write_file_atomically(mesh_path, std::vector<uint8_t>(text.begin(), text.end()));
    }

    output::MotionFile motion = q.motion;
    nlohmann::json meta = {{"source", "stacom synth (procedural)"},
                           {"seed", job.seed},
                           {"candidate", c.number},
                           {"object", q.object.id},
                           {"object_mesh", "objects/" + q.object.id + ".obj"},
                           {"object_mass_kg", q.object.mass},
                           {"split", split_name(job.split)},
                           {"motion_type", motion_type_name(c.type)},
                           {"phases", phases_json(q.plan)},
                           {"fps", 30},
                           {"hand_order", "left, right"},
                           {"quality", quality_json(q.quality)}};
    motion.meta_json = meta.dump();
    output::write_motion_npz((fs::path(dir) / (id + ".npz")).string(), motion);

    const int64_t T = q.poses.dim(0);
    wf::write_npz((fs::path(dir) / (id + "_contact.npz")).string(),
                  {{"points", wf::NpyArray::from_float32(q.contact_points.data(), {T, 2, 2, 3})},
                   {"valid", wf::NpyArray::from_float32(q.contact_valid.data(), {T, 2, 2})}});

    Rng rng(job.seed ^ 0x616666ull, uint64_t(c.object_index));  // "aff": the object's own surface samples
    const geometry::SurfaceSamples samples = geometry::sample_surface(q.object.mesh, kAffordanceSamples, rng);
    const std::vector<HeldPoint> held = held_points(q);
    const Tensor scores = contact_frequency(samples.points, held);
    const int64_t V = int64_t(q.object.mesh.vertices.size());
    Tensor vertices({V, 3});
    for (int64_t v = 0; v < V; ++v)
      for (int c = 0; c < 3; ++c) vertices.at(v, c) = float(q.object.mesh.vertices[size_t(v)][c]);
    const Tensor vertex_scores = contact_frequency(vertices, held);
    wf::write_npz((fs::path(dir) / (id + "_affordance.npz")).string(),
                  {{"sampled_scores", wf::NpyArray::from_float32(scores.data(), {kAffordanceSamples})},
                   {"points", wf::NpyArray::from_float32(samples.points.data(), {kAffordanceSamples, 3})},
                   {"normals", wf::NpyArray::from_float32(samples.normals.data(), {kAffordanceSamples, 3})},
                   {"vertex_scores", wf::NpyArray::from_float32(vertex_scores.data(), {V})}});
  } catch (const std::exception& e) {
    throw OutputError(dir + ": " + id + ": " + e.what());
  }
  nlohmann::json entry = rejected_entry(q, job, c);
  entry["written"] = true;
  entry["phases"] = phases_json(q.plan);
  entry.erase("rejected");
  entry["files"] = {id + ".npz", id + "_contact.npz", id + "_affordance.npz", "objects/" + q.object.id + ".obj"};
  return entry;
}

}  // namespace stacom::synth
