// tests/fuzz/tinygltf_impl.cpp — tinygltf's implementation, compiled into the libFuzzer binaries only (the
// engine links Debian's libtinygltf, built from this same header), so that the glTF parser beneath
// engine/geometry/gltf.cpp carries the coverage instrumentation and the sanitizers' checks. Images are never
// decoded (gltf.cpp installs a no-op image loader), so stb_image is left out.
#define TINYGLTF_IMPLEMENTATION
#define TINYGLTF_NO_STB_IMAGE
#define TINYGLTF_NO_STB_IMAGE_WRITE
#include <tiny_gltf.h>
