// tests/fuzz/fuzz_mesh.cpp — fuzz entry points of the mesh readers: OBJ (parsed in memory), glTF and GLB
// (written to the scratch folder with their extension and loaded through load_mesh, as the engine does).
#include <cstring>
#include <string>

#include "engine/geometry/mesh.h"
#include "tests/fuzz/fuzz_support.h"
#include "tests/fuzz/fuzz_targets.h"
#include "weights_format/npy.h"

namespace stacom::fuzz {

namespace {

// The file a .gltf may name as an external buffer ("uri": "buffer.bin", as in corpus/gltf/external_buffer.gltf):
// the tetrahedron's 4 float positions and 12 uint16 indices (tests/fuzz/make_corpus.py tetra_buffer).
void write_external_buffer() {
  static bool written = false;
  if (written) return;
  const float positions[12] = {0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1};
  const uint16_t indices[12] = {0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3};
  uint8_t bytes[72];
  std::memcpy(bytes, positions, 48);
  std::memcpy(bytes + 48, indices, 24);
  write_scratch("buffer.bin", bytes, sizeof bytes);
  written = true;
}

int run_mesh_file(const char* target, const char* name, const uint8_t* data, size_t size) {
  const std::string path = write_scratch(name, data, size);
  try {
    check_mesh(target, geometry::load_mesh(path));
    return 1;
  } catch (const wf::FormatError& e) {
    check_error_message(target, e, path);
    return 0;
  }
}

}  // namespace

int run_obj_input(const uint8_t* data, size_t size) {
  const std::string name = "fuzz.obj";
  try {
    check_mesh("obj", geometry::parse_obj(std::string(reinterpret_cast<const char*>(data), size), name));
    return 1;
  } catch (const wf::FormatError& e) {
    check_error_message("obj", e, name);
    return 0;
  }
}

int run_gltf_input(const uint8_t* data, size_t size) {
  write_external_buffer();
  return run_mesh_file("gltf", "fuzz.gltf", data, size);
}

int run_glb_input(const uint8_t* data, size_t size) { return run_mesh_file("glb", "fuzz.glb", data, size); }

}  // namespace stacom::fuzz
