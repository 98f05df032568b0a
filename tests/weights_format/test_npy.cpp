// tests/weights_format/test_npy.cpp — .npy round trips of every dtype and version, the
// half/bfloat16 conversions, and reading files written by NumPy itself (committed fixtures) and
// the real files of ../shared/data.
#include <doctest/doctest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <limits>

#include "tests/test_support.h"
#include "tests/weights_format/wf_test_util.h"
#include "weights_format/file_io.h"
#include "weights_format/npy.h"

using namespace stacom;
using namespace stacom::wf;

namespace {

NpyArray make_formula_array(DType dtype, std::vector<int64_t> shape) {
  NpyArray a;
  a.dtype = dtype;
  a.shape = shape;
  const int64_t n = a.numel();
  a.bytes.resize(size_t(n) * dtype_size(dtype));
  for (int64_t i = 0; i < n; ++i) {
    const double v = testutil::fixture_value(dtype, i);
    uint8_t* p = a.bytes.data() + size_t(i) * dtype_size(dtype);
    switch (dtype) {
      case DType::f32: {
        float f = float(v);
        std::memcpy(p, &f, 4);
        break;
      }
      case DType::f64:
        std::memcpy(p, &v, 8);
        break;
      case DType::f16: {
        uint16_t h = float32_to_float16(float(v));
        std::memcpy(p, &h, 2);
        break;
      }
      case DType::bf16: {
        uint16_t h = float32_to_bfloat16(float(v));
        std::memcpy(p, &h, 2);
        break;
      }
      case DType::i32: {
        int32_t x = int32_t(v);
        std::memcpy(p, &x, 4);
        break;
      }
      case DType::i64: {
        int64_t x = int64_t(v);
        std::memcpy(p, &x, 8);
        break;
      }
      case DType::u8:
        *p = uint8_t(v);
        break;
      case DType::u16: {
        uint16_t x = uint16_t(v);
        std::memcpy(p, &x, 2);
        break;
      }
      case DType::b1:
        *p = uint8_t(v);
        break;
      case DType::u32: {
        uint32_t x = uint32_t(v);
        std::memcpy(p, &x, 4);
        break;
      }
    }
  }
  return a;
}

void check_formula(const NpyArray& a, DType dtype, const std::vector<int64_t>& shape) {
  CHECK(a.dtype == dtype);
  CHECK(a.shape == shape);
  const std::vector<double> v = a.to_float64();
  REQUIRE(int64_t(v.size()) == a.numel());
  int64_t bad = 0;
  for (int64_t i = 0; i < a.numel(); ++i) bad += v[size_t(i)] != testutil::fixture_value(dtype, i);
  CHECK_MESSAGE(bad == 0, bad << " elements differ from the fixture formula");
}

const DType kAllDTypes[] = {DType::f32, DType::f64, DType::f16, DType::bf16, DType::i32,
                            DType::i64, DType::u8,  DType::u16, DType::b1};

}  // namespace

TEST_CASE("float16 conversions: exact values, rounding to nearest even, specials") {
  CHECK(float16_to_float32(0x3C00) == 1.0f);
  CHECK(float16_to_float32(0xC000) == -2.0f);
  CHECK(float16_to_float32(0x7BFF) == 65504.0f);
  CHECK(float16_to_float32(0x0001) == std::ldexp(1.0f, -24));     // smallest subnormal
  CHECK(float16_to_float32(0x03FF) == std::ldexp(1023.0f, -24));  // largest subnormal
  CHECK(std::isinf(float16_to_float32(0x7C00)));
  CHECK(std::isnan(float16_to_float32(0x7E00)));
  CHECK(std::signbit(float16_to_float32(0x8000)));
  // Every half value survives half → float → half.
  int bad = 0;
  for (uint32_t h = 0; h < 0x10000; ++h) {
    const float f = float16_to_float32(uint16_t(h));
    if (std::isnan(f)) {
      bad += !std::isnan(float16_to_float32(float32_to_float16(f)));
    } else {
      bad += float32_to_float16(f) != h;
    }
  }
  CHECK(bad == 0);
  // Ties to even: 1 + 2^-11 lies halfway between 1 and 1 + 2^-10.
  CHECK(float32_to_float16(1.0f + std::ldexp(1.0f, -11)) == 0x3C00);
  CHECK(float32_to_float16(1.0f + 3 * std::ldexp(1.0f, -11)) == 0x3C02);
  CHECK(float32_to_float16(65520.0f) == 0x7C00);  // rounds to inf
  CHECK(float32_to_float16(65519.0f) == 0x7BFF);
  CHECK(float32_to_float16(std::ldexp(1.0f, -25)) == 0x0000);  // halfway to the smallest subnormal → even (0)
  CHECK(float32_to_float16(std::ldexp(1.5f, -25)) == 0x0001);
  CHECK(float32_to_float16(std::ldexp(3.0f, -25)) == 0x0002);  // 1.5 subnormal ulps → ties to even 2
}

TEST_CASE("bfloat16 conversions") {
  CHECK(bfloat16_to_float32(0x3F80) == 1.0f);
  CHECK(float32_to_bfloat16(1.0f) == 0x3F80);
  CHECK(float32_to_bfloat16(1.0f + std::ldexp(1.0f, -8)) == 0x3F80);  // tie → even
  CHECK(float32_to_bfloat16(1.0f + 3 * std::ldexp(1.0f, -8)) == 0x3F82);
  CHECK(std::isnan(bfloat16_to_float32(float32_to_bfloat16(std::numeric_limits<float>::quiet_NaN()))));
}

TEST_CASE("npy round trip of every dtype, in memory and through a file") {
  const std::string dir = test::temp_dir("npy_roundtrip");
  for (DType dtype : kAllDTypes) {
    CAPTURE(dtype_name(dtype));
    for (const std::vector<int64_t>& shape : {std::vector<int64_t>{}, {0}, {7}, {3, 5}, {2, 3, 4}, {2, 1, 3, 1, 2}}) {
      const NpyArray a = make_formula_array(dtype, shape);
      const std::vector<uint8_t> bytes = serialize_npy(a);
      CHECK(bytes.size() % 64 == a.bytes.size() % 64);  // data starts at a multiple of 64
      NpyArray b = parse_npy(bytes.data(), bytes.size(), "memory");
      if (dtype == DType::bf16) {
        CHECK(b.dtype == DType::u16);  // bf16 is stored as '<u2': the manifest marks it
        b.reinterpret_bf16();
      }
      CHECK(b.bytes == a.bytes);
      check_formula(b, dtype, shape);
      const std::string path = dir + "/a.npy";
      write_npy(path, a);
      NpyArray c = read_npy(path);
      if (dtype == DType::bf16) c.reinterpret_bf16();
      CHECK(c.bytes == a.bytes);
      CHECK(c.shape == shape);
    }
  }
  // No temporary left behind.
  int files = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir)) files += (e.path().filename() != "a.npy");
  CHECK(files == 0);
}

TEST_CASE("npy writer switches to version 2.0 when the header needs more than 65535 bytes") {
  // Only a very long shape tuple makes such a header for our dtypes: rank 25000 is written (as
  // version 2.0, 64-byte aligned) but the reader refuses more than 64 dimensions, naming the field.
  NpyArray a;
  a.dtype = DType::u8;
  a.shape = std::vector<int64_t>(25000, 1);
  a.bytes = {42};
  const std::vector<uint8_t> bytes = serialize_npy(a);
  CHECK(bytes[6] == 2);
  CHECK((bytes.size() - 1) % 64 == 0);
  testutil::require_format_error([&] { parse_npy(bytes.data(), bytes.size(), "long.npy"); }, "long.npy",
                                 "header.shape");
}

TEST_CASE("npy version 3.0 preambles parse; a non-ASCII byte in a 1.0 header is rejected") {
  const NpyArray a = make_formula_array(DType::f32, {2, 2});
  const std::vector<uint8_t> v1 = serialize_npy(a);
  REQUIRE(v1[6] == 1);
  // Rebuild as 3.0: same header text, 4-byte header length.
  std::vector<uint8_t> v3(v1.begin(), v1.begin() + 8);
  v3[6] = 3;
  v3.insert(v3.end(), {v1[8], v1[9], 0, 0});
  v3.insert(v3.end(), v1.begin() + 10, v1.end());
  check_formula(parse_npy(v3.data(), v3.size(), "v3.npy"), DType::f32, {2, 2});
  std::vector<uint8_t> high = v1;
  high[10 + 60] = 0xE9;  // 'é' in latin-1, inside the space padding
  testutil::require_format_error([&] { parse_npy(high.data(), high.size(), "latin.npy"); }, "latin.npy", "header");
}

TEST_CASE("NpyArray conversions") {
  const NpyArray a = make_formula_array(DType::f64, {2, 3});
  const Tensor t = a.to_tensor("f", "x");
  CHECK(t.shape() == Shape({2, 3}));
  CHECK(t.at(1, 2) == float(testutil::fixture_value(DType::f64, 5)));
  const NpyArray back = NpyArray::from_tensor(t.transpose(0, 1));  // non-contiguous view → C-order copy
  CHECK(back.shape == std::vector<int64_t>{3, 2});
  CHECK(back.to_float32()[1] == t.at(1, 0));
  const NpyArray ints = make_formula_array(DType::i32, {4});
  CHECK(ints.to_int64() == std::vector<int64_t>{-20, -13, -6, 1});
  testutil::require_format_error([&] { a.to_int64("f.npy", "x"); }, "f.npy", "x");
  NpyArray big;
  big.dtype = DType::f32;
  big.shape = {1, 1, 1, 1, 2};
  big.bytes.resize(8);
  testutil::require_format_error([&] { big.to_tensor("f.npy", "x"); }, "f.npy", "x");
  const int64_t v[3] = {1, -2, 3};
  CHECK(NpyArray::from_int64(v, {3}).to_float32() == std::vector<float>{1, -2, 3});
  const uint8_t u[2] = {0, 255};
  CHECK(NpyArray::from_uint8(u, {2}).to_float64() == std::vector<double>{0, 255});
  testutil::require_format_error([&] { NpyArray::from_raw(DType::f32, {-1, 2}, nullptr); }, "<memory>", "shape");
}

TEST_CASE("files written by NumPy: every dtype, versions 2.0/3.0, Fortran order, big-endian, 0-D, empty, 5-D") {
  struct Case {
    const char* file;
    DType dtype;
    std::vector<int64_t> shape;
  };
  const Case cases[] = {
      {"dtype_f4.npy", DType::f32, {3, 5}},       {"dtype_f8.npy", DType::f64, {3, 5}},
      {"dtype_f2.npy", DType::f16, {3, 5}},       {"dtype_i4.npy", DType::i32, {3, 5}},
      {"dtype_i8.npy", DType::i64, {3, 5}},       {"dtype_u1.npy", DType::u8, {3, 5}},
      {"dtype_b1.npy", DType::b1, {3, 5}},        {"dtype_u2.npy", DType::u16, {3, 5}},
      {"version2_f4.npy", DType::f32, {2, 3, 4}}, {"version3_f4.npy", DType::f32, {2, 3, 4}},
      {"fortran_f4.npy", DType::f32, {3, 4, 5}},  {"bigendian_f8.npy", DType::f64, {4, 3}},
      {"bigendian_i4.npy", DType::i32, {7}},      {"scalar_f4.npy", DType::f32, {}},
      {"empty_f4.npy", DType::f32, {0, 3}},       {"rank5_f4.npy", DType::f32, {2, 1, 3, 1, 2}},
  };
  for (const Case& c : cases) {
    CAPTURE(c.file);
    const NpyArray a = read_npy(test::fixture_path(std::string("weights_format/") + c.file));
    check_formula(a, c.dtype, c.shape);
  }
  // The version bytes really are what the file names say (the fixture generator asked NumPy for them).
  const std::vector<uint8_t> v2 = read_file(test::fixture_path("weights_format/version2_f4.npy"), 1 << 20);
  const std::vector<uint8_t> v3 = read_file(test::fixture_path("weights_format/version3_f4.npy"), 1 << 20);
  CHECK(v2[6] == 2);
  CHECK(v3[6] == 3);
}

TEST_CASE("real data: trajectory.npy and the normalisation statistics") {
  const auto traj_path = test::shared_data("stacom_test01/trajectory.npy");
  if (!traj_path) return;
  const NpyArray traj = read_npy(*traj_path);
  CHECK(traj.dtype == DType::f32);
  CHECK(traj.shape == std::vector<int64_t>{156, 4, 4});
  const Tensor t = traj.to_tensor(*traj_path, "trajectory");
  // Rigid poses: the last row of every 4x4 matrix is (0, 0, 0, 1).
  int bad_rows = 0;
  for (int64_t f = 0; f < 156; ++f)
    bad_rows += !(t.at(f, 3, 0) == 0.f && t.at(f, 3, 1) == 0.f && t.at(f, 3, 2) == 0.f && t.at(f, 3, 3) == 1.f);
  CHECK(bad_rows == 0);
  for (const char* name : {"stacom_test01/global_mean_235.npy", "stacom_test01/global_std_235.npy"}) {
    const auto p = test::shared_data(name);
    if (!p) continue;
    const NpyArray a = read_npy(*p);
    CHECK(a.dtype == DType::f32);
    CHECK(a.shape == std::vector<int64_t>{235});
    for (float v : a.to_float32()) CHECK(std::isfinite(v));
  }
  if (const auto p = test::shared_data("stacom_test01/J_regressor_halpe_smplx.npy")) {
    const NpyArray a = read_npy(*p);
    CHECK(a.shape == std::vector<int64_t>{26, 10475});
  }
}

TEST_CASE("uint32 arrays (SMPL-X faces/kintree converted from pickles) round-trip and widen exactly") {
  // kintree_table's root parent is stored as 2^32 - 1 in such files.
  const uint32_t values[4] = {0u, 7u, 10474u, 4294967295u};
  NpyArray a;
  a.dtype = DType::u32;
  a.shape = {2, 2};
  a.bytes.resize(sizeof(values));
  std::memcpy(a.bytes.data(), values, sizeof(values));
  const std::vector<uint8_t> file = serialize_npy(a);
  const std::string text(file.begin(), file.end());
  CHECK(text.find("'<u4'") != std::string::npos);
  const NpyArray b = parse_npy(file.data(), file.size(), "u32.npy");
  CHECK(b.dtype == DType::u32);
  CHECK(b.shape == std::vector<int64_t>{2, 2});
  const std::vector<int64_t> ints = b.to_int64();
  CHECK(ints[3] == 4294967295LL);
  CHECK(ints[2] == 10474);
  CHECK(b.to_float64()[3] == 4294967295.0);
  CHECK(std::string(dtype_name(DType::u32)) == "uint32");
}
