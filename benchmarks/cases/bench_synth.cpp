// benchmarks/cases/bench_synth.cpp — the procedural generator (engine/synth) on the synthetic stand-in body:
//   synth_sequence   one 128-frame candidate sequence of `stacom synth` (object, plan, arrangement, both people's
//                    motion, the body forward for the labels and every quality figure), one thread. Successive
//                    repetitions cycle through the first 20 candidates of seed 1 (all five object kinds and four
//                    motion types, rejected ones included, as a data set meets them), so the median is per
//                    candidate of a real job. Files are not written (`stacom synth` adds them; see README.md).
#include <memory>

#include "benchmarks/harness.h"
#include "engine/body/synthetic_body.h"
#include "engine/synth/dataset.h"

namespace {

using namespace stacom;
using namespace stacom::bench;

STACOM_BENCH_CASE(synth_sequence) {
  Case c;
  c.name = "synth_sequence";
  c.description = "one 128-frame stacom synth candidate (two people, labels, quality), cycling 20 candidates";
  c.setup = [](const Context&) {
    struct State {
      std::vector<synth::Candidate> candidates;
      size_t next = 0;
      int64_t written = 0;
    };
    auto st = std::make_shared<State>();
    synth::DatasetJob job;
    job.count = 20;
    st->candidates = synth::job_candidates(job);
    return Work([st, job] {
      const synth::Candidate& k = st->candidates[st->next++ % st->candidates.size()];
      const synth::Sequence s = synth::make_sequence(
          body::default_body_model(), synth::catalogue_object(job.seed, k.object_index), k.type, job.seed, k.number);
      st->written += s.rejected.empty() ? 1 : 0;
    });
  };
  return c;
}

}  // namespace
