// weights_format/npy.cpp — the .npy reader and writer, NpyArray conversions and the half/bfloat16
// conversions.
//
// Format facts (NumPy's format.py documentation, "NEP 1 — A simple file format for NumPy arrays"):
// magic "\x93NUMPY", major, minor; version 1.0 has a 2-byte little-endian header length, 2.0 and
// 3.0 a 4-byte one; 3.0 means the header text is UTF-8 instead of latin-1. The header is a Python
// dict literal with exactly the keys 'descr', 'fortran_order' and 'shape', padded with spaces and
// ended by '\n' so that the data starts at a multiple of 64 bytes (16 in old NumPy).
#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>

#include "weights_format/file_io.h"
#include "weights_format/npy.h"

namespace stacom::wf {

// ---------------------------------------------------------------- half / bfloat16

float float16_to_float32(uint16_t h) {
  const uint32_t sign = uint32_t(h & 0x8000u) << 16;
  const uint32_t exponent = (h >> 10) & 0x1Fu;
  uint32_t mantissa = h & 0x3FFu;
  uint32_t bits;
  if (exponent == 0x1F) {
    bits = sign | 0x7F800000u | (mantissa << 13);  // inf or NaN (payload kept)
  } else if (exponent != 0) {
    bits = sign | ((exponent + 127 - 15) << 23) | (mantissa << 13);
  } else if (mantissa == 0) {
    bits = sign;  // ±0
  } else {
    // Subnormal half: value = mantissa · 2^-24; normalise it for float32.
    int e = -1;
    do {
      ++e;
      mantissa <<= 1;
    } while ((mantissa & 0x400u) == 0);
    bits = sign | uint32_t(127 - 15 - e) << 23 | ((mantissa & 0x3FFu) << 13);
  }
  float f;
  std::memcpy(&f, &bits, 4);
  return f;
}

uint16_t float32_to_float16(float f) {
  uint32_t bits;
  std::memcpy(&bits, &f, 4);
  const uint16_t sign = uint16_t((bits >> 16) & 0x8000u);
  const uint32_t abs_bits = bits & 0x7FFFFFFFu;
  if (abs_bits > 0x7F800000u) return uint16_t(sign | 0x7E00u | ((abs_bits >> 13) & 0x1FFu));  // NaN stays NaN
  if (abs_bits >= 0x477FF000u) return uint16_t(sign | 0x7C00u);                               // ≥ 65520 rounds to inf
  if (abs_bits < 0x38800000u) {
    // Result is subnormal (or zero) in half: value / 2^-24, rounded to nearest even.
    if (abs_bits < 0x33000000u) return sign;  // below half the smallest subnormal: ±0
    const uint32_t exponent = abs_bits >> 23;
    const uint32_t mantissa = (abs_bits & 0x7FFFFFu) | 0x800000u;
    const uint32_t shift = 126 - exponent;  // 14 + (112 - exponent) ... places to drop
    uint32_t half_mant = mantissa >> shift;
    const uint32_t rest = mantissa & ((1u << shift) - 1);
    const uint32_t halfway = 1u << (shift - 1);
    if (rest > halfway || (rest == halfway && (half_mant & 1u))) ++half_mant;
    return uint16_t(sign | half_mant);
  }
  // Normal: rebias the exponent, round the 13 dropped mantissa bits to nearest even.
  uint32_t v = abs_bits - (uint32_t(127 - 15) << 23);
  const uint32_t rest = v & 0x1FFFu;
  v >>= 13;
  if (rest > 0x1000u || (rest == 0x1000u && (v & 1u))) ++v;  // a carry into the exponent is correct rounding
  return uint16_t(sign | v);
}

float bfloat16_to_float32(uint16_t b) {
  const uint32_t bits = uint32_t(b) << 16;
  float f;
  std::memcpy(&f, &bits, 4);
  return f;
}

uint16_t float32_to_bfloat16(float f) {
  uint32_t bits;
  std::memcpy(&bits, &f, 4);
  if ((bits & 0x7FFFFFFFu) > 0x7F800000u) return uint16_t((bits >> 16) | 0x40u);  // quiet NaN
  const uint32_t rounding = 0x7FFFu + ((bits >> 16) & 1u);
  return uint16_t((bits + rounding) >> 16);
}

// ---------------------------------------------------------------- NpyArray

namespace {

// numel of `shape` with overflow detection; returns false on a negative extent or overflow.
bool checked_numel(const std::vector<int64_t>& shape, uint64_t& numel) {
  uint64_t n = 1;
  for (int64_t d : shape) {
    if (d < 0) return false;
    if (__builtin_mul_overflow(n, uint64_t(d), &n)) return false;
  }
  if (n > uint64_t(std::numeric_limits<int64_t>::max())) return false;
  numel = n;
  return true;
}

std::string shape_string(const std::vector<int64_t>& shape) {
  std::string s = "(";
  for (size_t i = 0; i < shape.size(); ++i) {
    if (i) s += ", ";
    s += std::to_string(shape[i]);
  }
  if (shape.size() == 1) s += ",";
  return s + ")";
}

template <class T>
T load(const uint8_t* p) {
  T v;
  std::memcpy(&v, p, sizeof(T));
  return v;
}

// Element i of `a` as double (every dtype converts exactly to double except i64 beyond 2^53).
double element_as_double(const NpyArray& a, int64_t i) {
  const uint8_t* p = a.bytes.data() + size_t(i) * dtype_size(a.dtype);
  switch (a.dtype) {
    case DType::f32:
      return load<float>(p);
    case DType::f64:
      return load<double>(p);
    case DType::f16:
      return float16_to_float32(load<uint16_t>(p));
    case DType::bf16:
      return bfloat16_to_float32(load<uint16_t>(p));
    case DType::i32:
      return load<int32_t>(p);
    case DType::i64:
      return double(load<int64_t>(p));
    case DType::u8:
      return *p;
    case DType::u16:
      return load<uint16_t>(p);
    case DType::b1:
      return *p ? 1.0 : 0.0;
    case DType::u32:
      return load<uint32_t>(p);
  }
  return 0.0;
}

NpyArray make_array(DType dtype, std::vector<int64_t> shape, const void* data) {
  uint64_t n = 0;
  if (!checked_numel(shape, n)) throw FormatError("", "shape", "negative extent or overflow in " + shape_string(shape));
  NpyArray a;
  a.dtype = dtype;
  a.shape = std::move(shape);
  a.bytes.resize(size_t(n) * dtype_size(dtype));
  if (!a.bytes.empty()) std::memcpy(a.bytes.data(), data, a.bytes.size());
  return a;
}

}  // namespace

int64_t NpyArray::numel() const {
  uint64_t n = 0;
  return checked_numel(shape, n) ? int64_t(n) : -1;
}

std::string NpyArray::shape_str() const { return shape_string(shape); }

std::vector<float> NpyArray::to_float32() const {
  const int64_t n = numel();
  std::vector<float> out(size_t(std::max<int64_t>(n, 0)));
  if (dtype == DType::f32) {
    if (n > 0) std::memcpy(out.data(), bytes.data(), size_t(n) * 4);
    return out;
  }
  // Narrowing f64/i64 to float32 rounds to nearest, as numpy's astype(float32) does.
  for (int64_t i = 0; i < n; ++i) {
    if (dtype == DType::f64)
      out[size_t(i)] = float(load<double>(bytes.data() + size_t(i) * 8));
    else if (dtype == DType::i64)
      out[size_t(i)] = float(load<int64_t>(bytes.data() + size_t(i) * 8));
    else
      out[size_t(i)] = float(element_as_double(*this, i));
  }
  return out;
}

std::vector<double> NpyArray::to_float64() const {
  const int64_t n = numel();
  std::vector<double> out(size_t(std::max<int64_t>(n, 0)));
  for (int64_t i = 0; i < n; ++i) out[size_t(i)] = element_as_double(*this, i);
  return out;
}

std::vector<int64_t> NpyArray::to_int64(const std::string& file, const std::string& field) const {
  const int64_t n = numel();
  std::vector<int64_t> out(size_t(std::max<int64_t>(n, 0)));
  for (int64_t i = 0; i < n; ++i) {
    const uint8_t* p = bytes.data() + size_t(i) * dtype_size(dtype);
    switch (dtype) {
      case DType::i32:
        out[size_t(i)] = load<int32_t>(p);
        break;
      case DType::i64:
        out[size_t(i)] = load<int64_t>(p);
        break;
      case DType::u8:
        out[size_t(i)] = *p;
        break;
      case DType::u16:
        out[size_t(i)] = load<uint16_t>(p);
        break;
      case DType::b1:
        out[size_t(i)] = *p ? 1 : 0;
        break;
      case DType::u32:
        out[size_t(i)] = load<uint32_t>(p);
        break;
      default:
        throw FormatError(file, field, std::string("expected an integer or bool array, got ") + dtype_name(dtype));
    }
  }
  return out;
}

Tensor NpyArray::to_tensor(const std::string& file, const std::string& field) const {
  if (shape.size() > size_t(kMaxDims))
    throw FormatError(file, field,
                      "rank " + std::to_string(shape.size()) + " array " + shape_str() +
                          " does not fit a Tensor (at most " + std::to_string(kMaxDims) + "-D)");
  Shape s;
  s.nd = int(shape.size());
  for (size_t i = 0; i < shape.size(); ++i) s.d[i] = shape[i];
  Tensor t(s);
  const std::vector<float> values = to_float32();
  if (!values.empty()) std::memcpy(t.data(), values.data(), values.size() * sizeof(float));
  return t;
}

void NpyArray::reinterpret_bf16() {
  if (dtype != DType::u16 && dtype != DType::bf16)
    throw FormatError("", "dtype", std::string("bfloat16 must be stored as '<u2', got ") + dtype_name(dtype));
  dtype = DType::bf16;
}

NpyArray NpyArray::from_float32(const float* data, std::vector<int64_t> shape) {
  return make_array(DType::f32, std::move(shape), data);
}

NpyArray NpyArray::from_tensor(const Tensor& t) {
  const Tensor c = t.contiguous();
  std::vector<int64_t> shape(c.shape().d.begin(), c.shape().d.begin() + c.ndim());
  return make_array(DType::f32, std::move(shape), c.data());
}

NpyArray NpyArray::from_int64(const int64_t* data, std::vector<int64_t> shape) {
  return make_array(DType::i64, std::move(shape), data);
}

NpyArray NpyArray::from_uint8(const uint8_t* data, std::vector<int64_t> shape) {
  return make_array(DType::u8, std::move(shape), data);
}

NpyArray NpyArray::from_raw(DType dtype, std::vector<int64_t> shape, const void* data) {
  return make_array(dtype, std::move(shape), data);
}

// ---------------------------------------------------------------- header dict parser

namespace {

constexpr uint8_t kMagic[6] = {0x93, 'N', 'U', 'M', 'P', 'Y'};
constexpr int kMaxRank = 64;                      // NumPy 2 allows 64 dimensions
constexpr int64_t kMaxExtent = int64_t(1) << 62;  // larger extents cannot describe real data

struct Header {
  bool has_descr = false, has_fortran = false, has_shape = false;
  std::string descr;
  bool fortran_order = false;
  std::vector<int64_t> shape;
};

// A recursive-descent reader of the one Python literal NumPy writes; anything else is an error.
class HeaderParser {
 public:
  HeaderParser(const std::string& text, const std::string& name) : s_(text), name_(name) {}

  Header parse() {
    Header h;
    skip_space();
    expect('{', "header", "must start with '{'");
    skip_space();
    while (peek() != '}') {
      const std::string key = parse_string("header");
      skip_space();
      expect(':', "header", "expected ':' after key '" + key + "'");
      skip_space();
      if (key == "descr") {
        if (h.has_descr) fail("header", "duplicate key 'descr'");
        if (peek() == '[') fail("header.descr", "structured (record) dtypes are not supported");
        h.descr = parse_string("header.descr");
        h.has_descr = true;
      } else if (key == "fortran_order") {
        if (h.has_fortran) fail("header", "duplicate key 'fortran_order'");
        h.fortran_order = parse_bool("header.fortran_order");
        h.has_fortran = true;
      } else if (key == "shape") {
        if (h.has_shape) fail("header", "duplicate key 'shape'");
        h.shape = parse_shape();
        h.has_shape = true;
      } else {
        fail("header", "unexpected key '" + key + "' (expected 'descr', 'fortran_order', 'shape')");
      }
      skip_space();
      if (peek() == ',') {
        ++pos_;
        skip_space();
      } else if (peek() != '}') {
        fail("header", "expected ',' or '}' after the value of '" + key + "'");
      }
    }
    ++pos_;  // '}'
    skip_space();
    if (pos_ != s_.size()) fail("header", "unexpected text after the closing '}'");
    if (!h.has_descr) fail("header.descr", "missing key 'descr'");
    if (!h.has_fortran) fail("header.fortran_order", "missing key 'fortran_order'");
    if (!h.has_shape) fail("header.shape", "missing key 'shape'");
    return h;
  }

 private:
  const std::string& s_;
  const std::string& name_;
  size_t pos_ = 0;

  [[noreturn]] void fail(const std::string& field, const std::string& problem) const {
    throw FormatError(name_, field, problem + " (at header offset " + std::to_string(pos_) + ")");
  }
  char peek() const { return pos_ < s_.size() ? s_[pos_] : '\0'; }
  void skip_space() {
    while (pos_ < s_.size() && (s_[pos_] == ' ' || s_[pos_] == '\t' || s_[pos_] == '\n' || s_[pos_] == '\r')) ++pos_;
  }
  void expect(char c, const std::string& field, const std::string& problem) {
    if (peek() != c) fail(field, problem);
    ++pos_;
  }
  std::string parse_string(const std::string& field) {
    const char quote = peek();
    if (quote != '\'' && quote != '"') fail(field, "expected a quoted string");
    ++pos_;
    std::string out;
    while (pos_ < s_.size() && s_[pos_] != quote) {
      if (s_[pos_] == '\\') fail(field, "escape sequences are not supported in header strings");
      out += s_[pos_++];
    }
    if (pos_ >= s_.size()) fail(field, "unterminated string");
    ++pos_;
    return out;
  }
  bool parse_bool(const std::string& field) {
    if (s_.compare(pos_, 4, "True") == 0) {
      pos_ += 4;
      return true;
    }
    if (s_.compare(pos_, 5, "False") == 0) {
      pos_ += 5;
      return false;
    }
    fail(field, "expected True or False");
  }
  std::vector<int64_t> parse_shape() {
    expect('(', "header.shape", "expected a tuple '(...)'");
    std::vector<int64_t> shape;
    skip_space();
    while (peek() != ')') {
      if (peek() == '-') fail("header.shape", "negative extent");
      if (peek() < '0' || peek() > '9') fail("header.shape", "expected a non-negative integer");
      int64_t v = 0;
      while (peek() >= '0' && peek() <= '9') {
        const int digit = peek() - '0';
        if (v > (kMaxExtent - digit) / 10)
          fail("header.shape", "extent larger than 2^62");  // checked before it can overflow
        v = v * 10 + digit;
        ++pos_;
      }
      if (peek() == 'L') ++pos_;  // Python 2 long literal, written by very old NumPy
      shape.push_back(v);
      if (int(shape.size()) > kMaxRank) fail("header.shape", "more than " + std::to_string(kMaxRank) + " dimensions");
      skip_space();
      if (peek() == ',') {
        ++pos_;
        skip_space();
      } else if (peek() != ')') {
        fail("header.shape", "expected ',' or ')'");
      }
    }
    ++pos_;
    return shape;
  }
};

// descr → dtype, and whether the stored bytes are big-endian.
void parse_descr(const std::string& descr, const std::string& name, DType& dtype, bool& big_endian) {
  if (descr.size() != 3) {
    if (descr.size() >= 2 && (descr[1] == 'O' || descr[0] == 'O'))
      throw FormatError(name, "header.descr", "object arrays (pickled Python objects) are not supported");
    throw FormatError(name, "header.descr",
                      "unsupported dtype '" + descr + "' (expected one of <f4 <f8 <f2 <i4 <i8 |u1 |b1 <u2 <u4)");
  }
  const char order = descr[0];
  const std::string code = descr.substr(1);
  struct Code {
    const char* code;
    DType type;
  };
  static constexpr Code kCodes[] = {{"f4", DType::f32}, {"f8", DType::f64}, {"f2", DType::f16},
                                    {"i4", DType::i32}, {"i8", DType::i64}, {"u1", DType::u8},
                                    {"b1", DType::b1},  {"u2", DType::u16}, {"u4", DType::u32}};
  const Code* found = nullptr;
  for (const Code& c : kCodes)
    if (code == c.code) found = &c;
  if (!found) {
    if (code[0] == 'O')
      throw FormatError(name, "header.descr", "object arrays (pickled Python objects) are not supported");
    throw FormatError(name, "header.descr",
                      "unsupported dtype '" + descr + "' (expected one of <f4 <f8 <f2 <i4 <i8 |u1 |b1 <u2 <u4)");
  }
  const size_t size = dtype_size(found->type);
  // '|' means "byte order not applicable": only meaningful for 1-byte types. '=' is native (this
  // engine only targets little-endian x86-64).
  if (order == '|' && size != 1)
    throw FormatError(name, "header.descr",
                      "byte order '|' is not meaningful for the multi-byte dtype '" + descr + "'");
  if (order != '<' && order != '>' && order != '=' && order != '|')
    throw FormatError(name, "header.descr",
                      "unknown byte-order mark '" + std::string(1, order) + "' in '" + descr + "'");
  dtype = found->type;
  big_endian = order == '>' && size > 1;
}

void byteswap_elements(std::vector<uint8_t>& bytes, size_t elem_size) {
  for (size_t i = 0; i + elem_size <= bytes.size(); i += elem_size)
    std::reverse(bytes.begin() + i, bytes.begin() + i + elem_size);
}

// Fortran (column-major) bytes → C (row-major) bytes. Walks C-order indices with a counter and
// maps each to its Fortran offset: sum_k i_k · prod_{j<k} d_j.
std::vector<uint8_t> fortran_to_c(const std::vector<uint8_t>& src, const std::vector<int64_t>& shape, size_t elem) {
  const size_t rank = shape.size();
  std::vector<uint8_t> dst(src.size());
  if (rank < 2 || src.empty()) return src;
  std::vector<int64_t> fstride(rank);  // fstride: (rank,) Fortran element strides
  int64_t st = 1;
  for (size_t k = 0; k < rank; ++k) {
    fstride[k] = st;
    st *= shape[k];
  }
  std::vector<int64_t> idx(rank, 0);  // idx: (rank,) the current C-order multi-index
  const size_t n = src.size() / elem;
  int64_t foff = 0;
  for (size_t i = 0; i < n; ++i) {
    std::memcpy(dst.data() + i * elem, src.data() + size_t(foff) * elem, elem);
    for (size_t k = rank; k-- > 0;) {  // increment the last index first (C order)
      ++idx[k];
      foff += fstride[k];
      if (idx[k] < shape[k]) break;
      foff -= fstride[k] * idx[k];
      idx[k] = 0;
    }
  }
  return dst;
}

}  // namespace

// ---------------------------------------------------------------- .npy read

NpyArray parse_npy(const uint8_t* data, size_t size, const std::string& name, const ReadLimits& limits) {
  if (size < 10)
    throw FormatError(name, "magic", "file is " + std::to_string(size) + " bytes, too short for a .npy preamble");
  if (std::memcmp(data, kMagic, 6) != 0) throw FormatError(name, "magic", "not a .npy file (expected \\x93NUMPY)");
  const int major = data[6], minor = data[7];
  if (!((major == 1 || major == 2 || major == 3) && minor == 0))
    throw FormatError(name, "version",
                      "unsupported .npy format version " + std::to_string(major) + "." + std::to_string(minor) +
                          " (expected 1.0, 2.0 or 3.0)");
  size_t preamble = 10;
  uint64_t header_len = uint64_t(data[8]) | uint64_t(data[9]) << 8;
  if (major >= 2) {
    if (size < 12) throw FormatError(name, "header length", "truncated preamble");
    header_len |= uint64_t(data[10]) << 16 | uint64_t(data[11]) << 24;
    preamble = 12;
  }
  if (header_len > limits.max_header_bytes)
    throw FormatError(
        name, "header length",
        std::to_string(header_len) + " bytes exceeds the limit of " + std::to_string(limits.max_header_bytes));
  if (header_len > size - preamble)
    throw FormatError(name, "header length",
                      std::to_string(header_len) + " bytes but only " + std::to_string(size - preamble) +
                          " follow the preamble (truncated file)");
  const std::string text(reinterpret_cast<const char*>(data + preamble), size_t(header_len));
  if (major < 3) {
    // Versions 1.0/2.0 are latin-1; NumPy only ever writes ASCII there for the dtypes we accept.
    for (unsigned char c : text)
      if (c >= 0x80)
        throw FormatError(name, "header", "non-ASCII byte in a version " + std::to_string(major) + ".0 header");
  }
  for (unsigned char c : text)
    if (c == 0) throw FormatError(name, "header", "NUL byte in the header");
  const Header h = HeaderParser(text, name).parse();
  NpyArray a;
  bool big_endian = false;
  parse_descr(h.descr, name, a.dtype, big_endian);
  uint64_t n = 0;
  if (!checked_numel(h.shape, n))
    throw FormatError(name, "header.shape", "element count of " + shape_string(h.shape) + " overflows");
  const size_t elem = dtype_size(a.dtype);
  uint64_t nbytes = 0;
  if (__builtin_mul_overflow(n, uint64_t(elem), &nbytes))
    throw FormatError(name, "header.shape", "byte count of " + shape_string(h.shape) + " overflows");
  if (nbytes > limits.max_array_bytes)
    throw FormatError(name, "header.shape",
                      shape_string(h.shape) + " needs " + std::to_string(nbytes) + " bytes, more than the limit of " +
                          std::to_string(limits.max_array_bytes));
  const size_t data_start = preamble + size_t(header_len);
  const uint64_t present = size - data_start;
  if (present < nbytes)
    throw FormatError(name, "data",
                      "shape " + shape_string(h.shape) + " " + h.descr + " needs " + std::to_string(nbytes) +
                          " bytes but only " + std::to_string(present) + " are present (truncated)");
  if (present > nbytes)
    throw FormatError(name, "data",
                      std::to_string(present - nbytes) + " unexpected bytes after the " + std::to_string(nbytes) +
                          " bytes of the array");
  a.shape = h.shape;
  a.bytes.assign(data + data_start, data + data_start + nbytes);
  if (big_endian) byteswap_elements(a.bytes, elem);
  if (h.fortran_order) a.bytes = fortran_to_c(a.bytes, a.shape, elem);
  return a;
}

NpyArray read_npy(const std::string& path, const ReadLimits& limits) {
  const std::vector<uint8_t> bytes = read_file(path, limits.max_array_bytes + limits.max_header_bytes + 16);
  return parse_npy(bytes.data(), bytes.size(), path, limits);
}

// ---------------------------------------------------------------- .npy write

std::vector<uint8_t> serialize_npy(const NpyArray& a) {
  uint64_t n = 0;
  if (!checked_numel(a.shape, n))
    throw FormatError("", "shape", "negative extent or overflow in " + shape_string(a.shape));
  if (a.bytes.size() != n * dtype_size(a.dtype))
    throw FormatError("", "bytes",
                      "holds " + std::to_string(a.bytes.size()) + " bytes, shape " + shape_string(a.shape) + " " +
                          dtype_name(a.dtype) + " needs " + std::to_string(n * dtype_size(a.dtype)));
  std::string header = std::string("{'descr': '") + dtype_descr(a.dtype) +
                       "', 'fortran_order': False, 'shape': " + shape_string(a.shape) + ", }";
  // Pad with spaces and a final '\n' so that the data starts at a multiple of 64 bytes, as NumPy does.
  size_t preamble = 10;
  size_t total = preamble + header.size() + 1;
  if ((total + 63) / 64 * 64 - preamble > 0xFFFF) {
    preamble = 12;  // version 2.0: 4-byte header length
    total = preamble + header.size() + 1;
  }
  const size_t padded = (total + 63) / 64 * 64;
  header.append(padded - total, ' ');
  header += '\n';
  const size_t header_len = header.size();
  // out: (preamble + header_len + data bytes,) the whole file
  std::vector<uint8_t> out(preamble + header_len + a.bytes.size());
  std::memcpy(out.data(), kMagic, 6);
  out[6] = preamble == 10 ? 1 : 2;
  out[7] = 0;
  for (size_t i = 0; i + 8 < preamble; ++i) out[8 + i] = uint8_t(header_len >> (8 * i));
  std::memcpy(out.data() + preamble, header.data(), header_len);
  if (!a.bytes.empty()) std::memcpy(out.data() + preamble + header_len, a.bytes.data(), a.bytes.size());
  return out;
}

void write_npy(const std::string& path, const NpyArray& a) {
  std::vector<uint8_t> bytes;
  try {
    bytes = serialize_npy(a);
  } catch (const FormatError& e) {
    throw FormatError(path, e.field(), e.problem());
  }
  write_file_atomic(path, bytes);
}

}  // namespace stacom::wf
