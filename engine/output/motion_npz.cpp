// engine/output/motion_npz.cpp — see motion_npz.h. The archive itself is weights_format's .npz writer and
// reader; this file owns the layout: which keys, which shapes, which values are allowed.
#include "engine/output/motion_npz.h"

#include <cmath>
#include <map>
#include <nlohmann/json.hpp>
#include <stdexcept>

#include "engine/version.h"
#include "weights_format/npy.h"

namespace stacom::output {
namespace {

using Shape = std::vector<int64_t>;

std::string shape_str(const Shape& s) {
  std::string out = "(";
  for (size_t i = 0; i < s.size(); ++i) out += (i ? ", " : "") + std::to_string(s[i]);
  return out + (s.size() == 1 ? ",)" : ")");
}

int64_t product(const Shape& s) {
  int64_t n = 1;
  for (int64_t d : s) n *= d;
  return n;
}

// The expected shape of every float array for S samples and T frames, in the order of docs/ARCHITECTURE.md §5b.
struct FloatField {
  const char* key;
  std::vector<float> MotionFile::*member;
  Shape shape;
};
std::vector<FloatField> float_fields(int64_t S, int64_t T) {
  const int64_t P = kMotionPersons;
  return {{"global_orient", &MotionFile::global_orient, {S, P, T, 3}},
          {"body_pose", &MotionFile::body_pose, {S, P, T, kBodyPoseJoints, 3}},
          {"betas", &MotionFile::betas, {S, P, kMotionBetas}},
          {"transl", &MotionFile::transl, {S, P, T, 3}},
          {"joints", &MotionFile::joints, {S, P, T, kMotionJoints, 3}},
          {"object_poses", &MotionFile::object_poses, {T, 4, 4}},
          {"contact_points", &MotionFile::contact_points, {S, T, P, kHands, 3}},
          {"contact_valid", &MotionFile::contact_valid, {S, T, P, kHands}}};
}

bool is_json_object(const std::string& text) {
  const auto parsed = nlohmann::json::parse(text, nullptr, /*allow_exceptions=*/false);
  return parsed.is_object();
}

}  // namespace

MotionFile MotionFile::zeros(int64_t samples, int64_t frames) {
  if (samples < 1 || frames < 1)
    throw std::invalid_argument("motion.npz: expected S ≥ 1 samples and T ≥ 1 frames, got S = " +
                                std::to_string(samples) + ", T = " + std::to_string(frames));
  MotionFile m;
  m.samples = samples;
  m.frames = frames;
  for (const auto& f : float_fields(samples, frames)) (m.*f.member).assign(size_t(product(f.shape)), 0.f);
  m.valid.assign(size_t(frames), 1);
  return m;
}

std::string make_motion_meta(const MotionMeta& meta) {
  nlohmann::json j = {{"seed", meta.seed},
                      {"steps", meta.steps},
                      {"mode", meta.mode},
                      {"weights_provenance", meta.weights_provenance},
                      {"stacom_version", stacom::version()},
                      {"fps", 30},
                      {"hand_order", "left, right"}};
  if (const GenerationRecord* g = meta.generation ? &*meta.generation : nullptr) {
    j["samples"] = g->samples;
    j["contact_weights_provenance"] = g->contact_weights_provenance;
    j["guidance"] = {{"contact", g->contact_guidance}, {"smooth", g->smooth_guidance}, {"prior", g->prior_guidance}};
    j["physics"] = g->physics;
    if (!g->physics_warnings.empty()) j["physics_warnings"] = g->physics_warnings;
    j["trained_weights"] = g->trained_weights;
    j["source_frames"] = g->source_frames;
    j["mask_padded_frames"] = g->mask_padded_frames;
    if (!g->window_starts.empty())
      j["windows"] = {{"starts", g->window_starts},
                      {"length", g->window_length},
                      {"overlap", g->window_overlap},
                      {"held", g->window_held}};
    if (!g->body_state_applied.empty())
      j["body_state"] = {{"source", "smpl.model.* of the motion weights"},
                         {"applied", g->body_state_applied},
                         {"joints_22_54_axis_angle", g->body_state_pose},
                         {"expression", g->body_state_expression}};
    j["contact_valid_threshold"] = g->contact_valid_threshold;
  }
  return j.dump();
}

void check_motion(const MotionFile& m) {
  if (m.samples < 1 || m.frames < 1)
    throw std::invalid_argument("motion.npz: samples, frames: expected S ≥ 1 and T ≥ 1, got S = " +
                                std::to_string(m.samples) + ", T = " + std::to_string(m.frames));
  for (const auto& f : float_fields(m.samples, m.frames)) {
    const auto& values = m.*f.member;
    if (int64_t(values.size()) != product(f.shape))
      throw std::invalid_argument(std::string("motion.npz: ") + f.key + ": expected " + shape_str(f.shape) + " = " +
                                  std::to_string(product(f.shape)) + " floats, got " + std::to_string(values.size()));
    for (size_t i = 0; i < values.size(); ++i)
      if (!std::isfinite(values[i]))
        throw std::invalid_argument(std::string("motion.npz: ") + f.key + ": element " + std::to_string(i) +
                                    " is NaN or infinite");
  }
  for (float v : m.contact_valid)
    if (v != 0.f && v != 1.f)
      throw std::invalid_argument("motion.npz: contact_valid: expected 0 or 1, got " + std::to_string(v));
  if (int64_t(m.valid.size()) != m.frames)
    throw std::invalid_argument("motion.npz: valid: expected (" + std::to_string(m.frames) + ",), got " +
                                std::to_string(m.valid.size()) + " values");
  for (uint8_t v : m.valid)
    if (v > 1) throw std::invalid_argument("motion.npz: valid: expected 0 or 1, got " + std::to_string(v));
  if (!is_json_object(m.meta_json)) throw std::invalid_argument("motion.npz: meta: expected a JSON object");
}

void write_motion_npz(const std::string& path, const MotionFile& m) {
  check_motion(m);
  std::map<std::string, wf::NpyArray> arrays;
  for (const auto& f : float_fields(m.samples, m.frames))
    arrays[f.key] = wf::NpyArray::from_float32((m.*f.member).data(), f.shape);
  arrays["valid"] = wf::NpyArray::from_uint8(m.valid.data(), {m.frames});
  const std::vector<uint8_t> meta(m.meta_json.begin(), m.meta_json.end());
  arrays["meta"] = wf::NpyArray::from_uint8(meta.data(), {int64_t(meta.size())});
  wf::write_npz(path, arrays, /*compress=*/false);  // stored, as np.savez does; atomic
}

MotionFile read_motion_npz(const std::string& path) {
  const wf::NpzReader npz(path);
  auto require = [&](const char* key) {
    if (!npz.has(key)) throw wf::FormatError(path, key, "missing (motion.npz needs it, see docs/ARCHITECTURE.md §5b)");
    return npz.read(key);
  };

  // S and T come from global_orient; every other array must agree with them.
  const wf::NpyArray orient = require("global_orient");
  if (orient.shape.size() != 4 || orient.shape[1] != kMotionPersons || orient.shape[3] != 3)
    throw wf::FormatError(path, "global_orient", "expected (S, 2, T, 3), got " + shape_str(orient.shape));
  MotionFile m;
  m.samples = orient.shape[0];
  m.frames = orient.shape[2];
  if (m.samples < 1 || m.frames < 1)
    throw wf::FormatError(path, "global_orient",
                          "expected S ≥ 1 samples and T ≥ 1 frames, got " + shape_str(orient.shape));

  for (const auto& f : float_fields(m.samples, m.frames)) {
    const wf::NpyArray a = std::string(f.key) == "global_orient" ? orient : require(f.key);
    if (a.dtype != wf::DType::f32 && a.dtype != wf::DType::f64)
      throw wf::FormatError(path, f.key, std::string("expected float32 (or float64), got ") + wf::dtype_name(a.dtype));
    if (a.shape != f.shape)
      throw wf::FormatError(path, f.key,
                            "expected " + shape_str(f.shape) + " for S = " + std::to_string(m.samples) +
                                ", T = " + std::to_string(m.frames) + ", got " + shape_str(a.shape));
    auto& values = m.*f.member;
    values = a.to_float32();
    for (size_t i = 0; i < values.size(); ++i)
      if (!std::isfinite(values[i]))
        throw wf::FormatError(path, f.key,
                              "element " + std::to_string(i) + " is NaN or infinite (or overflows float32)");
  }
  for (size_t i = 0; i < m.contact_valid.size(); ++i)
    if (m.contact_valid[i] != 0.f && m.contact_valid[i] != 1.f)
      throw wf::FormatError(
          path, "contact_valid",
          "element " + std::to_string(i) + " is " + std::to_string(m.contact_valid[i]) + ", expected 0 or 1");

  const wf::NpyArray valid = require("valid");
  if (valid.dtype != wf::DType::u8 && valid.dtype != wf::DType::b1)
    throw wf::FormatError(path, "valid", std::string("expected uint8 (or bool), got ") + wf::dtype_name(valid.dtype));
  if (valid.shape != Shape{m.frames})
    throw wf::FormatError(path, "valid",
                          "expected (" + std::to_string(m.frames) + ",) for T = " + std::to_string(m.frames) +
                              ", got " + shape_str(valid.shape));
  m.valid.assign(valid.bytes.begin(), valid.bytes.end());
  for (size_t i = 0; i < m.valid.size(); ++i)
    if (m.valid[i] > 1)
      throw wf::FormatError(path, "valid",
                            "element " + std::to_string(i) + " is " + std::to_string(m.valid[i]) + ", expected 0 or 1");

  const wf::NpyArray meta = require("meta");
  if (meta.dtype != wf::DType::u8 || meta.shape.size() != 1)
    throw wf::FormatError(
        path, "meta",
        std::string("expected (N,) uint8 UTF-8 JSON, got ") + wf::dtype_name(meta.dtype) + " " + shape_str(meta.shape));
  m.meta_json.assign(meta.bytes.begin(), meta.bytes.end());
  const auto parsed = nlohmann::json::parse(m.meta_json, nullptr, /*allow_exceptions=*/false);
  if (parsed.is_discarded()) throw wf::FormatError(path, "meta", "not valid UTF-8 JSON");
  if (!parsed.is_object())
    throw wf::FormatError(path, "meta", "expected a JSON object, got " + std::string(parsed.type_name()));
  return m;
}

}  // namespace stacom::output
