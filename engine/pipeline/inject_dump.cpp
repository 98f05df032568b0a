// engine/pipeline/inject_dump.cpp — reading `--inject` and writing `--dump` .npz files (see inject_dump.h).
#include "engine/pipeline/inject_dump.h"

#include <map>
#include <set>

#include "weights_format/npy.h"

namespace stacom::pipeline {
namespace {

// -1 in `dims` accepts any size there.
Tensor read_checked(const wf::NpzReader& z, const std::string& key, const std::vector<int64_t>& dims) {
  const wf::NpyArray a = z.read(key);
  bool ok = a.shape.size() == dims.size();
  for (size_t i = 0; ok && i < dims.size(); ++i) ok = dims[i] < 0 || a.shape[i] == dims[i];
  if (!ok) {
    std::string want = "(";
    for (size_t i = 0; i < dims.size(); ++i)
      want += (i ? ", " : "") + (dims[i] < 0 ? std::string("*") : std::to_string(dims[i]));
    throw wf::FormatError(z.path(), key, "must have shape " + want + "), got " + a.shape_str());
  }
  if (a.numel() == 0) throw wf::FormatError(z.path(), key, "is empty");
  return a.to_tensor(z.path(), key);
}

}  // namespace

Injection read_injection(const std::string& path) {
  const wf::NpzReader z(path);
  static const std::set<std::string> known = {"x0",          "surface_points", "surface_normals", "bps",
                                              "bps_contact", "bps_motion",     "contact_points",  "contact_valid",
                                              "affordance",  "probe_x",        "probe_t"};
  for (const std::string& k : z.keys())
    if (!known.count(k)) throw wf::FormatError(path, k, "is not an inject key (see docs/ARCHITECTURE.md §3)");
  Injection in;
  const auto get = [&](const char* key, const std::vector<int64_t>& dims, Tensor& out) {
    if (z.has(key)) out = read_checked(z, key, dims);
  };
  get("x0", {-1, -1, 2, 235}, in.x0);
  get("surface_points", {-1, 3}, in.surface_points);
  get("surface_normals", {-1, 3}, in.surface_normals);
  get("bps", {-1}, in.bps);
  get("bps_contact", {-1}, in.bps_contact);
  get("bps_motion", {-1}, in.bps_motion);
  get("contact_points", {-1, 2, 2, 3}, in.contact_points);
  get("contact_valid", {-1, 2, 2}, in.contact_valid);
  get("affordance", {-1}, in.affordance);
  get("probe_x", {-1, 2, 235}, in.probe_x);
  if (z.has("probe_t")) {
    const wf::NpyArray t = z.read("probe_t");
    if (t.numel() != 1) throw wf::FormatError(path, "probe_t", "must be a scalar, got " + t.shape_str());
    in.probe_t = t.to_float32()[0];
    in.has_probe_t = true;
  }
  if (!in.probe_x.empty() && !in.has_probe_t) throw wf::FormatError(path, "probe_t", "is required with probe_x");
  return in;
}

void write_dump(const std::string& path, const Dump& dump) {
  std::map<std::string, wf::NpyArray> arrays;
  const auto put = [&](const char* key, const Tensor& t) {
    if (!t.empty()) arrays[key] = wf::NpyArray::from_tensor(t.contiguous());
  };
  put("contact_points", dump.contact_points);
  put("contact_logits", dump.contact_logits);
  put("cond", dump.cond);
  put("obj_tokens", dump.obj_tokens);
  put("probe_velocity", dump.probe_velocity);
  put("out", dump.out);
  const auto stack = [&](const char* key, const std::vector<Tensor>& steps) {
    if (steps.empty()) return;
    const Shape s = steps[0].shape();
    std::vector<int64_t> shape = {static_cast<int64_t>(steps.size())};
    for (int i = 0; i < s.nd; ++i) shape.push_back(s[i]);
    std::vector<float> data;  // data: (K, S, T, P, F)
    data.reserve(static_cast<size_t>(steps.size() * s.numel()));
    for (const Tensor& t : steps) {
      if (t.shape() != s) throw wf::FormatError(path, key, "steps differ in shape");
      const Tensor c = t.contiguous();
      data.insert(data.end(), c.data(), c.data() + c.numel());
    }
    arrays[key] = wf::NpyArray::from_float32(data.data(), shape);
  };
  stack("x_steps", dump.x_steps);
  stack("v_steps", dump.v_steps);
  wf::write_npz(path, arrays);
}

}  // namespace stacom::pipeline
