// tests/fuzz/fuzz_support.cpp — see fuzz_support.h.
#include "tests/fuzz/fuzz_support.h"

#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>

namespace stacom::fuzz {

namespace fs = std::filesystem;

namespace {

std::string& scratch_path() {
  static std::string path;
  return path;
}

void remove_scratch() {
  std::error_code ec;
  if (!scratch_path().empty()) fs::remove_all(scratch_path(), ec);
}

bool one_line(const std::string& s) { return s.find('\n') == std::string::npos && s.find('\r') == std::string::npos; }

}  // namespace

const std::string& scratch_dir() {
  std::string& path = scratch_path();
  if (path.empty()) {
    std::error_code ec;
    // $TMPDIR when set, else the RAM disk when there is one (every input is a file write), else /tmp.
    fs::path base = std::getenv("TMPDIR") ? fs::temp_directory_path(ec) : fs::path("/dev/shm");
    if (ec || ::access(base.c_str(), W_OK) != 0) base = "/tmp";
    const fs::path dir = base / ("stacom-fuzz-" + std::to_string(::getpid()));
    fs::create_directories(dir, ec);
    if (ec) invariant_failed("support", "cannot create the scratch folder " + dir.string() + ": " + ec.message());
    path = dir.string();
    std::atexit(remove_scratch);
  }
  return path;
}

std::string write_scratch(const std::string& name, const uint8_t* data, size_t size) {
  const std::string path = scratch_dir() + "/" + name;
  // A new file rather than a truncated one: ext4 flushes a file rewritten after truncation when it is closed.
  ::unlink(path.c_str());
  std::ofstream out(path, std::ios::binary);
  out.write(reinterpret_cast<const char*>(data), std::streamsize(size));
  out.close();
  if (!out) invariant_failed("support", "cannot write " + path);
  return path;
}

void invariant_failed(const char* target, const std::string& what) {
  std::fprintf(stderr, "fuzz %s: %s\n", target, what.c_str());
  std::fflush(stderr);
  std::abort();
}

void check_error_message(const char* target, const std::exception& e, const std::string& file) {
  const std::string message = e.what();
  if (!one_line(message)) invariant_failed(target, "error message spans several lines: " + message);
  if (message.find(file) == std::string::npos)
    invariant_failed(target, "error message does not name the file " + file + ": " + message);
}

void check_mesh(const char* target, const geometry::LoadedMesh& loaded) {
  const geometry::TriMesh& mesh = loaded.mesh;
  const int64_t vertices = int64_t(mesh.vertices.size());
  if (mesh.faces.empty()) invariant_failed(target, "a mesh without triangles was accepted");
  for (const geometry::Vec3& v : mesh.vertices)
    if (!std::isfinite(v.x) || !std::isfinite(v.y) || !std::isfinite(v.z))
      invariant_failed(target, "a non-finite vertex was accepted");
  for (const auto& face : mesh.faces)
    for (int32_t index : face)
      if (index < 0 || index >= vertices)
        invariant_failed(target,
                         "face index " + std::to_string(index) + " outside [0, " + std::to_string(vertices) + ")");
  if (!mesh.vertex_normals.empty() && int64_t(mesh.vertex_normals.size()) != vertices)
    invariant_failed(
        target, std::to_string(mesh.vertex_normals.size()) + " normals for " + std::to_string(vertices) + " vertices");
  for (const std::string& w : loaded.warnings)
    if (!one_line(w)) invariant_failed(target, "warning spans several lines: " + w);
  volatile double sink = geometry::surface_area(mesh);
  sink = sink + double(geometry::edge_report(mesh).boundary_edges);
  (void)sink;
}

}  // namespace stacom::fuzz
