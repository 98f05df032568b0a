// tools/cli/inspect.cpp — `stacom inspect FILE`: what a weights folder / .npz / .npy holds (manifest
// summary; each tensor's name, dtype, shape and min/max/mean), validated on the way.
//
// Bad input throws (FormatError or std::runtime_error); main.cpp prints the one-line message and
// exits with kExitBadInput (3). Each file kind has its own inspect function, chosen by
// inspect_path(); the data files (meshes, trajectories, motion.npz, gt_contact.npz, affordance .npz) are
// inspect_data.cpp's, registered in kInspectors before the generic .npz/.npy listing.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include "tools/cli/commands.h"
#include "tools/cli/exit_codes.h"
#include "tools/cli/inspect_data.h"
#include "weights_format/manifest.h"
#include "weights_format/npy.h"

namespace stacom::cli {

namespace fs = std::filesystem;

namespace {

struct ArrayStats {
  double min = 0, max = 0, mean = 0;
  int64_t non_finite = 0;
  bool numeric = false;  // float dtypes only
};

ArrayStats float_stats(const wf::NpyArray& a) {
  ArrayStats s;
  if (a.dtype != wf::DType::f32 && a.dtype != wf::DType::f64 && a.dtype != wf::DType::f16 && a.dtype != wf::DType::bf16)
    return s;
  s.numeric = true;
  const std::vector<double> v = a.to_float64();
  double lo = std::numeric_limits<double>::infinity(), hi = -lo, sum = 0;
  int64_t finite = 0;
  for (double x : v) {
    if (!std::isfinite(x)) {
      ++s.non_finite;
      continue;
    }
    lo = std::min(lo, x);
    hi = std::max(hi, x);
    sum += x;
    ++finite;
  }
  if (finite) {
    s.min = lo;
    s.max = hi;
    s.mean = sum / double(finite);
  }
  return s;
}

std::string human_bytes(uint64_t n) {
  char buf[32];
  if (n < 10000)
    std::snprintf(buf, sizeof buf, "%llu B", static_cast<unsigned long long>(n));
  else if (n < 10000000)
    std::snprintf(buf, sizeof buf, "%.1f kB", double(n) / 1e3);
  else
    std::snprintf(buf, sizeof buf, "%.1f MB", double(n) / 1e6);
  return buf;
}

void print_array_line(const std::string& name, const wf::NpyArray& a, size_t name_width) {
  const ArrayStats s = float_stats(a);
  std::printf("  %-*s %-8s %-16s", int(name_width), name.c_str(), wf::dtype_name(a.dtype), a.shape_str().c_str());
  if (s.numeric && a.numel() > 0) std::printf(" min %11.4g  max %11.4g  mean %11.4g", s.min, s.max, s.mean);
  if (s.non_finite) std::printf("  non-finite: %lld", static_cast<long long>(s.non_finite));
  std::printf("\n");
}

std::string compact(const nlohmann::json& j, size_t max_chars = 240) {
  std::string s = j.dump();
  if (s.size() > max_chars) s = s.substr(0, max_chars - 3) + "...";
  return s;
}

// A weights folder or weights .npz: manifest summary, then every tensor read and checked against
// the manifest (WeightsFile::read), with statistics. Non-finite weights are an error.
void inspect_weights(const std::string& path) {
  const wf::WeightsFile w = wf::WeightsFile::open(path);
  const wf::Manifest& m = w.manifest();
  std::printf("%s: weights %s (%s v%d)\n", path.c_str(), w.is_npz() ? ".npz" : "folder", m.format.c_str(),
              m.format_version);
  std::printf("architecture:  %s\n", m.architecture.c_str());
  std::printf("config:        %s\n", compact(m.config).c_str());
  std::printf("normalisation: %s\n", compact(m.normalisation).c_str());
  std::printf("bps:           %s\n", compact(m.bps).c_str());
  std::printf("provenance:    %s\n", compact(m.provenance).c_str());
  size_t width = 4;
  for (const wf::TensorSpec& t : m.tensors) width = std::max(width, t.name.size());
  int64_t elements = 0;
  uint64_t bytes = 0;
  std::printf("tensors (%zu):\n", m.tensors.size());
  for (const wf::TensorSpec& t : m.tensors) {
    const wf::NpyArray a = w.read(t.name);  // throws on any disagreement with the manifest
    print_array_line(t.name, a, width);
    const ArrayStats s = float_stats(a);
    if (s.non_finite)
      throw wf::FormatError(path, t.name, std::to_string(s.non_finite) + " non-finite values in a weight tensor");
    elements += a.numel();
    bytes += a.bytes.size();
  }
  std::printf("valid: %zu tensors, %lld elements, %s, every tensor matches the manifest\n", m.tensors.size(),
              static_cast<long long>(elements), human_bytes(bytes).c_str());
  const auto trained = m.provenance.find("trained");
  if (trained != m.provenance.end() && trained->is_boolean() && !trained->get<bool>())
    std::printf("note: these are seeded test weights, not a trained model\n");
}

// A plain .npz (no manifest): every array listed and read.
void inspect_npz(const std::string& path) {
  const wf::NpzReader r(path);
  const std::vector<std::string> keys = r.keys();
  std::printf("%s: .npz archive, %zu arrays\n", path.c_str(), keys.size());
  size_t width = 4;
  for (const std::string& k : keys) width = std::max(width, k.size());
  for (const std::string& k : keys) print_array_line(k, r.read(k), width);
}

void inspect_npy(const std::string& path) {
  const wf::NpyArray a = wf::read_npy(path);
  std::printf("%s: .npy array\n", path.c_str());
  print_array_line("data", a, 4);
}

bool has_extension(const std::string& path, const char* ext) { return fs::path(path).extension().string() == ext; }

bool is_weights_npz(const std::string& path) {
  return has_extension(path, ".npz") && wf::NpzReader(path).has(wf::kManifestEntry);
}

struct Inspector {
  const char* kind;
  std::function<bool(const std::string&)> matches;
  std::function<void(const std::string&)> run;
};

// In order: the first inspector whose `matches` accepts the path runs.
const std::vector<Inspector>& inspectors() {
  static const std::vector<Inspector> kInspectors = {
      {"weights folder", [](const std::string& p) { return fs::is_directory(p); }, inspect_weights},
      {"weights .npz", is_weights_npz, inspect_weights},
      // The data files of inspect_data.h; archives are then listed array by array.
      {"mesh", is_mesh_file, inspect_mesh},
      {"motion.npz", is_motion_npz, [](const std::string& p) { inspect_motion(p), inspect_npz(p); }},
      {"gt_contact.npz", is_gt_contact_npz, [](const std::string& p) { inspect_gt_contact(p), inspect_npz(p); }},
      {"affordance .npz", is_affordance_npz, [](const std::string& p) { inspect_affordance(p), inspect_npz(p); }},
      {"trajectory", is_trajectory_file,
       [](const std::string& p) { inspect_trajectory(p), has_extension(p, ".npz") ? inspect_npz(p) : inspect_npy(p); }},
      {".npz archive", [](const std::string& p) { return has_extension(p, ".npz"); }, inspect_npz},
      {".npy array", [](const std::string& p) { return has_extension(p, ".npy"); }, inspect_npy},
  };
  return kInspectors;
}

void inspect_path(const std::string& path) {
  std::error_code ec;
  if (!fs::exists(path, ec)) throw wf::FormatError(path, "file", "does not exist");
  for (const Inspector& i : inspectors())
    if (i.matches(path)) return i.run(path);
  throw wf::FormatError(path, "file",
                        "unsupported kind (expected a weights folder, .npz, .npy, or a mesh .obj/.gltf/.glb)");
}

}  // namespace

void add_inspect_command(CLI::App& app) {
  CLI::App* inspect = app.add_subcommand(
      "inspect",
      "Print and validate what a file holds: weights (folder/.npz/.npy), mesh (.obj/.gltf/.glb), trajectory "
      "((T,4,4) .npy/.npz), motion.npz, gt_contact.npz, affordance .npz");
  auto path = std::make_shared<std::string>();
  inspect->add_option("FILE", *path, "weights folder, .npz, .npy, or mesh")->required();
  inspect->callback([path] { inspect_path(*path); });
}

}  // namespace stacom::cli
