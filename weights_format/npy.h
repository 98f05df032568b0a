// weights_format/npy.h — NumPy .npy / .npz arrays: reading and writing, with strict validation.
//
// Every reader validates before it allocates: the header's length, dict syntax, dtype, shape (and
// the product of the shape against overflow and against the bytes actually present). Failures throw
// FormatError naming the file, the field and what was expected. Arrays keep their stored dtype;
// to_float32() widens (f64/f16/bf16/ints/bool → float32) for the engine. bfloat16 has no NumPy
// dtype: it is stored as '<u2' and marked as bf16 by the weights manifest (see SPEC.md), which calls
// reinterpret_bf16().
#pragma once

#include <cstddef>
#include <cstdint>
#include <map>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "kernels/tensor.h"

namespace stacom::wf {

// Thrown for every malformed or unexpected input. what() is one line: "<file>: <field>: <problem>".
class FormatError : public std::runtime_error {
 public:
  FormatError(const std::string& file, const std::string& field, const std::string& problem);
  const std::string& file() const { return file_; }
  const std::string& field() const { return field_; }
  const std::string& problem() const { return problem_; }

 private:
  std::string file_, field_, problem_;
};

enum class DType { f32, f64, f16, bf16, i32, i64, u8, u16, b1, u32 };
const char* dtype_name(DType t);  // "float32", "float64", "float16", "bfloat16", "int32", ...
const char* dtype_descr(
    DType t);  // the .npy descr: "<f4", "<f8", "<f2", "<u2" (bf16), "<i4", "<i8", "|u1", "<u2", "|b1"
size_t dtype_size(DType t);
DType dtype_from_name(const std::string& name);  // inverse of dtype_name; throws std::invalid_argument

// A host array in C order and little-endian byte order, whatever the file had.
struct NpyArray {
  DType dtype = DType::f32;
  std::vector<int64_t> shape;  // any rank (SMPL-X files hold 3-D arrays, motion.npz 5-D ones)
  std::vector<uint8_t> bytes;  // numel * dtype_size

  int64_t numel() const;
  std::string shape_str() const;  // "(2, 3)"

  // Widened copy as float32 in a Tensor (rank ≤ 4; throws FormatError otherwise).
  Tensor to_tensor(const std::string& file = "", const std::string& field = "") const;
  std::vector<float> to_float32() const;
  std::vector<double> to_float64() const;
  std::vector<int64_t> to_int64(const std::string& file = "",
                                const std::string& field = "") const;  // integer/bool dtypes only
  // Reinterprets a '<u2' array as bfloat16 (the manifest says so).
  void reinterpret_bf16();

  static NpyArray from_float32(const float* data, std::vector<int64_t> shape);
  static NpyArray from_tensor(const Tensor& t);
  static NpyArray from_int64(const int64_t* data, std::vector<int64_t> shape);
  static NpyArray from_uint8(const uint8_t* data, std::vector<int64_t> shape);
  // Any dtype from raw little-endian element bytes (numel(shape) * dtype_size(dtype) of them).
  static NpyArray from_raw(DType dtype, std::vector<int64_t> shape, const void* data);
  template <class T>
  const T* as() const {
    return reinterpret_cast<const T*>(bytes.data());
  }
};

// IEEE half and bfloat16 conversions (round to nearest even when narrowing; NaN stays NaN).
float float16_to_float32(uint16_t h);
uint16_t float32_to_float16(float f);
float bfloat16_to_float32(uint16_t b);
uint16_t float32_to_bfloat16(float f);

// Limits that keep hostile files from allocating absurd memory.
struct ReadLimits {
  size_t max_header_bytes = 1 << 20;             // .npy header dict
  uint64_t max_array_bytes = uint64_t(8) << 30;  // one array (8 GiB)
};

// .npy. `name` labels errors (a path, or "archive.npz:key.npy").
// Accepts versions 1.0/2.0/3.0, byte orders '<' '=' '>' ('|' for 1-byte types), fortran_order
// (transposed to C order on load) and the dtypes of DType; trailing bytes after the data are an error.
NpyArray parse_npy(const uint8_t* data, size_t size, const std::string& name, const ReadLimits& = {});
NpyArray read_npy(const std::string& path, const ReadLimits& = {});
std::vector<uint8_t> serialize_npy(const NpyArray& a);  // format version 1.0 (2.0 if the header needs it)
// Written to a temporary file beside `path` ("<path>.tmp.<pid>") and renamed: never a partial file.
void write_npy(const std::string& path, const NpyArray& a);

// .npz (zip of .npy; stored and deflate entries). Entries are read lazily by key; keys are the
// member names without the ".npy" suffix. Entries that are not .npy (or pickled object arrays) are
// listed but only fail when read.
class NpzReader {
 public:
  explicit NpzReader(const std::string& path, const ReadLimits& = {});
  ~NpzReader();
  NpzReader(NpzReader&&) noexcept;
  NpzReader& operator=(NpzReader&&) noexcept;
  const std::string& path() const;
  std::vector<std::string> keys() const;
  bool has(const std::string& key) const;
  NpyArray read(const std::string& key) const;        // FormatError "missing key" if absent
  uint64_t entry_size(const std::string& key) const;  // uncompressed bytes of the member
  struct Impl;

 private:
  explicit NpzReader(std::unique_ptr<Impl> impl);
  friend NpzReader open_npz_memory(std::vector<uint8_t> bytes, const std::string& name, const ReadLimits&);
  std::unique_ptr<Impl> impl_;
};

// Also parse an in-memory archive (used by the fuzzer).
NpzReader open_npz_memory(std::vector<uint8_t> bytes, const std::string& name, const ReadLimits& = {});

// Writes an .npz (deflate when `compress`, else stored), atomically (temporary name + rename).
void write_npz(const std::string& path, const std::map<std::string, NpyArray>& arrays, bool compress = false);
// The same archive as bytes. `force_zip64` writes ZIP64 extra fields even for small members (as
// NumPy's savez does); it exists so that tests can exercise the ZIP64 path without 4 GiB files.
std::vector<uint8_t> serialize_npz(const std::map<std::string, NpyArray>& arrays, bool compress = false,
                                   bool force_zip64 = false);

}  // namespace stacom::wf
