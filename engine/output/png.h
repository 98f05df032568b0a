// engine/output/png.h — PNG encoding of an Image (stb_image_write, Debian's libstb-dev) and an atomic write.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "engine/output/rasterise.h"

namespace stacom::output {

// PNG bytes of an 8-bit RGB image. Throws std::invalid_argument for an empty or inconsistent image.
std::vector<uint8_t> encode_png(const Image& image);
// encode_png, written to a temporary name and renamed. Throws std::runtime_error on I/O failure.
void write_png(const std::string& path, const Image& image);

}  // namespace stacom::output
