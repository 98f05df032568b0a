// tests/output/glb_reader.h — a minimal, strict GLB reader for the tests: splits the container into its
// JSON and BIN chunks (checking the header, chunk types, lengths and 4-byte padding) and reads accessors
// back as doubles. Written from the glTF 2.0 specification §4.4 (binary glTF layout), independently of
// engine/output/gltf_scene.cpp.
#pragma once

#include <cstdint>
#include <cstring>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <vector>

namespace stacom::test {

struct Glb {
  nlohmann::json json;
  std::vector<uint8_t> bin;
};

inline uint32_t read_u32(const std::vector<uint8_t>& b, size_t at) {
  if (at + 4 > b.size()) throw std::runtime_error("glb: truncated at byte " + std::to_string(at));
  return uint32_t(b[at]) | uint32_t(b[at + 1]) << 8 | uint32_t(b[at + 2]) << 16 | uint32_t(b[at + 3]) << 24;
}

inline Glb parse_glb(const std::vector<uint8_t>& bytes) {
  if (read_u32(bytes, 0) != 0x46546C67u) throw std::runtime_error("glb: bad magic");
  if (read_u32(bytes, 4) != 2) throw std::runtime_error("glb: version is not 2");
  if (read_u32(bytes, 8) != bytes.size()) throw std::runtime_error("glb: header length differs from the file size");
  const uint32_t json_length = read_u32(bytes, 12);
  if (read_u32(bytes, 16) != 0x4E4F534Au) throw std::runtime_error("glb: first chunk is not JSON");
  if (json_length % 4 != 0) throw std::runtime_error("glb: JSON chunk not padded to 4 bytes");
  if (20 + size_t(json_length) > bytes.size()) throw std::runtime_error("glb: JSON chunk overruns the file");
  Glb out;
  out.json = nlohmann::json::parse(bytes.begin() + 20, bytes.begin() + 20 + json_length);
  const size_t bin_at = 20 + json_length;
  if (bin_at == bytes.size()) return out;
  const uint32_t bin_length = read_u32(bytes, bin_at);
  if (read_u32(bytes, bin_at + 4) != 0x004E4942u) throw std::runtime_error("glb: second chunk is not BIN");
  if (bin_length % 4 != 0) throw std::runtime_error("glb: BIN chunk not padded to 4 bytes");
  if (bin_at + 8 + size_t(bin_length) != bytes.size())
    throw std::runtime_error("glb: BIN chunk length does not end the file");
  out.bin.assign(bytes.begin() + bin_at + 8, bytes.end());
  return out;
}

inline int components_of(const std::string& type) {
  if (type == "SCALAR") return 1;
  if (type == "VEC2") return 2;
  if (type == "VEC3") return 3;
  if (type == "VEC4") return 4;
  if (type == "MAT4") return 16;
  throw std::runtime_error("glb: unexpected accessor type " + type);
}

// Accessor `index` as doubles, count × components, tightly packed views only (what the writer makes).
inline std::vector<double> read_accessor(const Glb& glb, int index) {
  const auto& acc = glb.json.at("accessors").at(index);
  const auto& view = glb.json.at("bufferViews").at(acc.at("bufferView").get<int>());
  if (view.contains("byteStride")) throw std::runtime_error("glb: interleaved views are not expected");
  const size_t count = acc.at("count").get<size_t>();
  const int components = components_of(acc.at("type").get<std::string>());
  const int type = acc.at("componentType").get<int>();
  const size_t size = type == 5126 || type == 5125 ? 4 : type == 5123 ? 2 : 1;
  const size_t offset = view.at("byteOffset").get<size_t>() + acc.value("byteOffset", size_t(0));
  if (offset % size != 0) throw std::runtime_error("glb: accessor misaligned");
  if (offset + count * components * size > view.at("byteOffset").get<size_t>() + view.at("byteLength").get<size_t>() ||
      offset + count * components * size > glb.bin.size())
    throw std::runtime_error("glb: accessor overruns its view");
  std::vector<double> out(count * components);
  const uint8_t* p = glb.bin.data() + offset;
  for (size_t i = 0; i < out.size(); ++i) {
    if (type == 5126) {
      float f;
      std::memcpy(&f, p + i * 4, 4);
      out[i] = f;
    } else if (type == 5125) {
      uint32_t u;
      std::memcpy(&u, p + i * 4, 4);
      out[i] = u;
    } else if (type == 5123) {
      uint16_t u;
      std::memcpy(&u, p + i * 2, 2);
      out[i] = u;
    } else if (type == 5121) {
      out[i] = p[i];
    } else {
      throw std::runtime_error("glb: unexpected component type " + std::to_string(type));
    }
  }
  return out;
}

}  // namespace stacom::test
