// tests/fuzz/fuzz_object.cpp — fuzz entry points of the object's optional files (engine/pipeline/object_input.h):
// the gt_contact.npz reader, for a trajectory of kContactFrames frames (the frame count of the seeds in
// corpus/contacts), and the affordance reader. Accepted arrays are checked against what the readers promise.
#include <cmath>
#include <string>

#include "engine/errors.h"
#include "engine/pipeline/object_input.h"
#include "tests/fuzz/fuzz_support.h"
#include "tests/fuzz/fuzz_targets.h"
#include "weights_format/npy.h"

namespace stacom::fuzz {

namespace {

constexpr int64_t kContactFrames = 3;  // tests/fuzz/make_corpus.py OBJECT_TARGET_FRAMES

}  // namespace

int run_contacts_input(const uint8_t* data, size_t size) {
  const char* target = "contacts";
  const std::string path = write_scratch("gt_contact.npz", data, size);
  try {
    const pipeline::ContactsFile c = pipeline::read_contacts_file(path, kContactFrames);
    if (c.points.shape() != Shape{kContactFrames, 2, 2, 3} || c.valid.shape() != Shape{kContactFrames, 2, 2})
      invariant_failed(target, "accepted points " + c.points.shape().str() + ", valid " + c.valid.shape().str());
    for (int64_t i = 0; i < c.points.numel(); ++i)
      if (!std::isfinite(c.points.data()[i])) invariant_failed(target, "a non-finite point was accepted");
    for (int64_t i = 0; i < c.valid.numel(); ++i)
      if (!(c.valid.data()[i] >= 0.f && c.valid.data()[i] <= 1.f))
        invariant_failed(target, "validity outside [0, 1] accepted");
    return 1;
  } catch (const wf::FormatError& e) {
    check_error_message(target, e, path);
  } catch (const InputError& e) {
    check_error_message(target, e, path);
  }
  return 0;
}

int run_affordance_input(const uint8_t* data, size_t size) {
  const char* target = "affordance";
  const std::string path = write_scratch("affordance.npz", data, size);
  try {
    const Tensor scores = pipeline::read_affordance_file(path);
    if (scores.ndim() != 1 || scores.dim(0) < 1) invariant_failed(target, "accepted scores " + scores.shape().str());
    for (int64_t i = 0; i < scores.numel(); ++i)
      if (!std::isfinite(scores.data()[i])) invariant_failed(target, "a non-finite score was accepted");
    return 1;
  } catch (const wf::FormatError& e) {
    check_error_message(target, e, path);
  } catch (const InputError& e) {
    check_error_message(target, e, path);
  }
  return 0;
}

}  // namespace stacom::fuzz
