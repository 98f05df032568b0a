// engine/synth/dataset.h — procedural data sets on disk: which candidate sequences a job makes (a seed, a count,
// a split, a shard), and the files of one sequence:
//   <id>.npz            the motion.npz layout (one sample), meta: source, seed, index, object, motion type, the
//                       phases (approach, grasp, lift, carry, lower, release, step-back as frame ranges), quality
//   <id>_contact.npz    the gt_contact.npz layout: points (T, 2, 2, 3) world, valid (T, 2, 2)
//   <id>_affordance.npz sampled_scores (N,) over N = 1024 surface samples of the object (their points and normals
//                       too) and vertex_scores (V,) over the mesh's vertices: contact-frequency labels in [0, 1]
//   objects/<object>.obj the object's mesh (object frame, metres), once per object
// and index.json: one entry per candidate (written or rejected, with the reason and the quality figures).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "engine/synth/sequence.h"

namespace stacom::synth {

struct DatasetJob {
  uint64_t seed = 1;
  int64_t count = 100;  // candidates: catalogue objects 0, 1, … of the split until `count` are tried
  Split split = Split::Train;
  int64_t shard = 0, shards = 1;  // this process makes the candidates c with c % shards == shard
  int64_t frames = 128;
};

// The candidates of a job in order: (candidate number, catalogue object index, motion type).
struct Candidate {
  int64_t number = 0, object_index = 0;
  MotionType type = MotionType::Lift;
};
std::vector<Candidate> job_candidates(const DatasetJob& job);

// Writes one sequence's files into `dir` (atomically each) and returns its index entry. Throws OutputError.
nlohmann::json write_sequence(const std::string& dir, const Sequence& sequence, const DatasetJob& job,
                              const Candidate& candidate);
// A sequence's quality figures as the index and motion.npz's meta hold them (metres, m/s, radians).
nlohmann::json quality_json(const Quality& quality);
// The index entry of a rejected candidate.
nlohmann::json rejected_entry(const Sequence& sequence, const DatasetJob& job, const Candidate& candidate);

// A mesh as Wavefront OBJ text (v and f lines, 1-based indices).
std::string obj_text(const geometry::TriMesh& mesh);

}  // namespace stacom::synth
