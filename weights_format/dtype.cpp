// weights_format/dtype.cpp — FormatError and the dtype table shared by the .npy reader and writer.
#include <stdexcept>
#include <string>

#include "weights_format/npy.h"

namespace stacom::wf {

namespace {

// The message stays one line whatever bytes a file put into it (a zip member's name, a .npy header key):
// control characters become '?'.
std::string one_line(std::string message) {
  for (char& c : message)
    if (static_cast<unsigned char>(c) < 0x20 || c == 0x7f) c = '?';
  return message;
}

}  // namespace

FormatError::FormatError(const std::string& file, const std::string& field, const std::string& problem)
    : std::runtime_error(one_line((file.empty() ? std::string("<memory>") : file) + ": " + field + ": " + problem)),
      file_(file),
      field_(field),
      problem_(problem) {}

namespace {
struct DTypeInfo {
  DType type;
  const char* name;
  const char* descr;
  size_t size;
};
constexpr DTypeInfo kDTypes[] = {
    {DType::f32, "float32", "<f4", 4},   {DType::f64, "float64", "<f8", 8}, {DType::f16, "float16", "<f2", 2},
    {DType::bf16, "bfloat16", "<u2", 2}, {DType::i32, "int32", "<i4", 4},   {DType::i64, "int64", "<i8", 8},
    {DType::u8, "uint8", "|u1", 1},      {DType::u16, "uint16", "<u2", 2},  {DType::b1, "bool", "|b1", 1},
    {DType::u32, "uint32", "<u4", 4},  // faces/kintree of SMPL-X files converted from pickles
};
const DTypeInfo& info(DType t) {
  for (const DTypeInfo& d : kDTypes)
    if (d.type == t) return d;
  throw std::invalid_argument("unknown DType");
}
}  // namespace

const char* dtype_name(DType t) { return info(t).name; }
const char* dtype_descr(DType t) { return info(t).descr; }
size_t dtype_size(DType t) { return info(t).size; }

DType dtype_from_name(const std::string& name) {
  for (const DTypeInfo& d : kDTypes)
    if (name == d.name) return d.type;
  throw std::invalid_argument("unknown dtype name '" + name + "'");
}

}  // namespace stacom::wf
