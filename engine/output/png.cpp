// engine/output/png.cpp — see png.h. The project's one translation unit that defines
// STB_IMAGE_WRITE_IMPLEMENTATION; STB_IMAGE_WRITE_STATIC keeps its functions private to this file, so they
// cannot clash with the copy in Debian's libstb that libtinygltf links.
#include "engine/output/png.h"

#include <stdexcept>

#define STB_IMAGE_WRITE_IMPLEMENTATION
#define STB_IMAGE_WRITE_STATIC
#include <stb/stb_image_write.h>

#include "engine/output/atomic_file.h"

namespace stacom::output {
namespace {
void append_bytes(void* context, void* data, int size) {
  auto* out = static_cast<std::vector<uint8_t>*>(context);
  const auto* p = static_cast<const uint8_t*>(data);
  out->insert(out->end(), p, p + size);
}
}  // namespace

std::vector<uint8_t> encode_png(const Image& image) {
  if (image.width <= 0 || image.height <= 0 || image.rgb.size() != size_t(image.width) * size_t(image.height) * 3)
    throw std::invalid_argument("encode_png: expected a non-empty (height, width, 3) image, got " +
                                std::to_string(image.width) + " × " + std::to_string(image.height) + " with " +
                                std::to_string(image.rgb.size()) + " bytes");
  std::vector<uint8_t> out;
  if (stbi_write_png_to_func(append_bytes, &out, image.width, image.height, 3, image.rgb.data(), image.width * 3) == 0)
    throw std::runtime_error("encode_png: stb_image_write failed");
  return out;
}

void write_png(const std::string& path, const Image& image) { write_file_atomically(path, encode_png(image)); }

}  // namespace stacom::output
