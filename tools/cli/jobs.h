// tools/cli/jobs.h — the job file of `stacom generate --jobs FILE.jsonl`: one JSON object per line, one
// generation each (README "Many generations: --jobs"). Reading it never throws for a bad line: the line becomes
// a failed job with its one-line error, so that one typo does not stop a data set of thousands.
//
// Keys of a line (unknown keys are an error, so a typo is not silently ignored):
//   "out"         required: the output folder (motion.npz, scene.glb, preview.png)
//   "mesh"        the object mesh (.obj/.gltf/.glb)     "trajectory"  (T, 4, 4) .npy/.npz
//                 (both or neither: neither = the embedded default box and lift-and-carry)
//   "scale"       mesh scale (default 1)                "affordance"  sampled_scores .npz
//   "contacts"    gt_contact.npz layout (the contacts then come from it)
//   "seed"        the noise seed (default: --seed)      "batch"       samples (default: --batch)
// Relative paths are relative to the job file's folder. Blank lines and lines starting with # are skipped.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "engine/stacom.h"

namespace stacom::cli {

struct Job {
  ObjectFiles files;             // empty mesh and trajectory: the embedded default object
  std::optional<uint64_t> seed;  // absent: the command line's
  std::optional<int> samples;
  std::string out;
};

struct JobLine {
  int line = 0;              // 1-based line number in the file
  int index = 0;             // 0-based among the file's jobs (what --shard counts)
  std::optional<Job> job;    // absent: `error` says why
  std::string error;
};

// Every job line of the file. Throws InputError when the file cannot be read.
std::vector<JobLine> read_jobs(const std::string& path);

// True when the folder holds all three outputs of a generation.
bool outputs_exist(const std::string& folder);

}  // namespace stacom::cli
