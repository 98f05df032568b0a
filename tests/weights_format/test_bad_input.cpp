// tests/weights_format/test_bad_input.cpp — every kind of bad input the readers must refuse with a
// one-line FormatError naming the file and the field (and never a crash or an absurd allocation):
// .npy (truncation, magic, header length, header dict, dtype, shape overflow, short data), .npz
// (corrupt zip records, bad deflate streams, entry sizes that lie, CRC), manifests and weights.
#include <doctest/doctest.h>

#include <cstring>
#include <filesystem>
#include <fstream>

#include "tests/test_support.h"
#include "tests/weights_format/wf_test_util.h"
#include "weights_format/file_io.h"
#include "weights_format/manifest.h"
#include "weights_format/test_weights.h"

using namespace stacom;
using namespace stacom::wf;
using testutil::require_format_error;
namespace fs = std::filesystem;

namespace {

// A .npy file whose header text is `dict` (padded as NumPy pads it) followed by `data_bytes` zeros.
std::vector<uint8_t> npy_with_header(const std::string& dict, size_t data_bytes, int major = 1) {
  std::string header = dict;
  const size_t pre = major == 1 ? 10 : 12;
  while ((pre + header.size() + 1) % 64) header += ' ';
  header += '\n';
  std::vector<uint8_t> out = {0x93, 'N', 'U', 'M', 'P', 'Y', uint8_t(major), 0};
  out.push_back(uint8_t(header.size()));
  out.push_back(uint8_t(header.size() >> 8));
  if (major != 1) out.insert(out.end(), {0, 0});
  out.insert(out.end(), header.begin(), header.end());
  out.resize(out.size() + data_bytes, 0);
  return out;
}

void npy_error(const std::vector<uint8_t>& bytes, const std::string& field, const ReadLimits& limits = {}) {
  require_format_error([&] { parse_npy(bytes.data(), bytes.size(), "bad.npy", limits); }, "bad.npy", field);
}

std::vector<uint8_t> good_npy() { return serialize_npy(test_weight_array(1, "x.weight", {4, 6})); }

std::vector<uint8_t> good_npz(bool compress) {
  std::map<std::string, NpyArray> m;
  m["a"] = test_weight_array(1, "a.weight", {16, 16});
  m["b"] = test_weight_array(1, "b.bias", {5});
  return serialize_npz(m, compress);
}

size_t find_sig(const std::vector<uint8_t>& b, uint32_t sig, size_t from = 0) {
  for (size_t i = from; i + 4 <= b.size(); ++i)
    if (uint32_t(b[i] | b[i + 1] << 8 | b[i + 2] << 16 | uint32_t(b[i + 3]) << 24) == sig) return i;
  FAIL("signature not found");
  return 0;
}
void put32(std::vector<uint8_t>& b, size_t at, uint32_t v) {
  for (int k = 0; k < 4; ++k) b[at + k] = uint8_t(v >> (8 * k));
}
uint32_t get32(const std::vector<uint8_t>& b, size_t at) {
  return uint32_t(b[at] | b[at + 1] << 8 | b[at + 2] << 16 | uint32_t(b[at + 3]) << 24);
}

void npz_error(const std::vector<uint8_t>& bytes, const std::string& field) {
  require_format_error(
      [&] {
        const NpzReader r = open_npz_memory(bytes, "bad.npz");
        for (const std::string& k : r.keys()) (void)r.read(k);
      },
      "bad.npz", field);
}

constexpr uint32_t kCentralSig = 0x02014b50, kLocalSig = 0x04034b50, kEndSig = 0x06054b50;

}  // namespace

// ------------------------------------------------------------------------------------------- .npy

TEST_CASE("npy: truncated anywhere") {
  const std::vector<uint8_t> good = good_npy();
  npy_error(std::vector<uint8_t>(good.begin(), good.begin() + 5), "magic");           // inside the magic
  npy_error(std::vector<uint8_t>(good.begin(), good.begin() + 40), "header length");  // inside the header
  npy_error(std::vector<uint8_t>(good.begin(), good.end() - 1), "data");              // one byte of data short
  npy_error({}, "magic");
}

TEST_CASE("npy: wrong magic and unsupported versions") {
  std::vector<uint8_t> b = good_npy();
  b[1] = 'M';
  npy_error(b, "magic");
  b = good_npy();
  b[6] = 4;
  npy_error(b, "version");
  b = good_npy();
  b[7] = 1;
  npy_error(b, "version");
}

TEST_CASE("npy: oversized header length (beyond the limit, or beyond the file)") {
  std::vector<uint8_t> b = npy_with_header("{'descr': '<f4', 'fortran_order': False, 'shape': (2,), }", 8, 2);
  b[8] = 0xFF;
  b[9] = 0xFF;
  b[10] = 0xFF;
  b[11] = 0x7F;  // 2 GiB header
  npy_error(b, "header length");
  ReadLimits small;
  small.max_header_bytes = 32;
  npy_error(good_npy(), "header length", small);
  std::vector<uint8_t> c = good_npy();
  c[9] = 0x40;  // header length 16 kB > file
  npy_error(c, "header length");
}

TEST_CASE("npy: malformed header dicts") {
  const char* bad[] = {
      "['descr', '<f4']",                                                         // not a dict
      "{'descr': '<f4', 'fortran_order': False, 'shape': (2,)",                   // unclosed
      "{'descr': '<f4', 'fortran_order': False}",                                 // missing shape
      "{'fortran_order': False, 'shape': (2,), }",                                // missing descr
      "{'descr': '<f4', 'shape': (2,), }",                                        // missing fortran_order
      "{'descr': '<f4', 'fortran_order': Maybe, 'shape': (2,), }",                // not a bool
      "{'descr': '<f4', 'fortran_order': False, 'shape': [2], }",                 // list, not tuple
      "{'descr': '<f4', 'fortran_order': False, 'shape': (-2,), }",               // negative
      "{'descr': '<f4', 'fortran_order': False, 'shape': (2.5,), }",              // not an integer
      "{'descr': '<f4', 'fortran_order': False, 'shape': (2,), 'x': 1}",          // unknown key
      "{'descr': '<f4', 'descr': '<f4', 'fortran_order': False, 'shape': (2,)}",  // duplicate
      "{'descr': '<f4' 'fortran_order': False, 'shape': (2,)}",                   // missing comma
      "{'descr': '<f4\\n', 'fortran_order': False, 'shape': (2,)}",               // escape
      "{'descr': '<f4', 'fortran_order': False, 'shape': (2,)} trailing",         // text after '}'
      "{'descr: '<f4', 'fortran_order': False, 'shape': (2,)}",                   // broken quotes
  };
  for (const char* d : bad) {
    CAPTURE(d);
    npy_error(npy_with_header(d, 8), "header");
  }
  // A NUL byte inside the header.
  std::vector<uint8_t> b = npy_with_header("{'descr': '<f4', 'fortran_order': False, 'shape': (2,), }", 8);
  b[70] = 0;
  npy_error(b, "header");
}

TEST_CASE("npy: unknown and unsupported dtypes") {
  for (const char* d : {"<c8", "<f16", "<U5", "|O", "|S3", "<i2", "<u8", "<f3", "|f4", "*f4", "f4", ""}) {
    CAPTURE(d);
    npy_error(npy_with_header(std::string("{'descr': '") + d + "', 'fortran_order': False, 'shape': (2,), }", 64),
              "header.descr");
  }
  npy_error(npy_with_header("{'descr': [('a', '<f4')], 'fortran_order': False, 'shape': (2,), }", 8), "header.descr");
}

TEST_CASE("npy: shape product overflow and absurd sizes never allocate") {
  // 2^62 · 2^62 overflows int64; (2^31, 2^31) float32 is 16 EiB: both fail before any allocation.
  npy_error(npy_with_header(
                "{'descr': '<f4', 'fortran_order': False, 'shape': (4611686018427387904, 4611686018427387904), }", 8),
            "header.shape");
  npy_error(npy_with_header("{'descr': '<f8', 'fortran_order': False, 'shape': (2147483648, 2147483648), }", 8),
            "header.shape");
  npy_error(npy_with_header("{'descr': '<f4', 'fortran_order': False, 'shape': (99999999999999999999,), }", 8),
            "header.shape");
  // 1 GiB claimed, 8 bytes present: "data", still before allocating.
  npy_error(npy_with_header("{'descr': '<f4', 'fortran_order': False, 'shape': (268435456,), }", 8), "data");
  ReadLimits small;
  small.max_array_bytes = 16;
  npy_error(npy_with_header("{'descr': '<f4', 'fortran_order': False, 'shape': (5,), }", 20), "header.shape", small);
}

TEST_CASE("npy: data shorter than the shape, and trailing bytes") {
  npy_error(npy_with_header("{'descr': '<f8', 'fortran_order': False, 'shape': (3, 4), }", 95), "data");
  npy_error(npy_with_header("{'descr': '<f8', 'fortran_order': False, 'shape': (3, 4), }", 97), "data");
  npy_error(npy_with_header("{'descr': '<f8', 'fortran_order': False, 'shape': (), }", 0), "data");
}

TEST_CASE("npy: files on disk name their path; missing files too") {
  const std::string dir = test::temp_dir("bad_npy");
  const std::string path = dir + "/broken.npy";
  std::vector<uint8_t> b = good_npy();
  b.erase(b.end() - 3, b.end());  // cut the last 3 data bytes
  write_file_atomic(path, b);
  require_format_error([&] { read_npy(path); }, path, "data");
  require_format_error([&] { read_npy(dir + "/absent.npy"); }, "absent.npy", "file");
  require_format_error([&] { read_npy(dir); }, dir, "file");  // a directory
}

// ------------------------------------------------------------------------------------------- .npz

TEST_CASE("npz: corrupt zip structure") {
  const std::vector<uint8_t> good = good_npz(false);
  npz_error(std::vector<uint8_t>(good.begin(), good.begin() + 10), "zip end record");  // truncated to nothing
  npz_error(std::vector<uint8_t>(good.begin(), good.end() - 30), "zip end record");    // end record cut off
  npz_error(good_npy(), "zip end record");                                             // not a zip at all
  std::vector<uint8_t> b = good;
  b[find_sig(b, kCentralSig)] ^= 0xFF;  // central directory signature
  npz_error(b, "zip central directory");
  b = good;
  const size_t end = find_sig(b, kEndSig);
  put32(b, end + 16, get32(b, end + 16) + 7);  // central directory offset
  npz_error(b, "zip central directory");
  b = good;
  b[end + 10] = 200;  // entry count far larger than the directory holds
  npz_error(b, "zip central directory");
  b = good;
  b[find_sig(b, kLocalSig)] ^= 0xFF;  // local header signature
  npz_error(b, "zip local header");
  b = good;
  const size_t cd = find_sig(b, kCentralSig);
  put32(b, cd + 42, 0x7FFFFFF0);  // local header offset out of range
  npz_error(b, "zip local header");
  b = good;
  b[cd + 10] = 12;  // compression method 12 (bzip2)
  npz_error(b, "zip entry");
  b = good;
  b[cd + 8] |= 1;  // encrypted
  npz_error(b, "zip entry");
  // Duplicate keys: rename the second member to the first one's name.
  b = good;
  const size_t cd2 = find_sig(b, kCentralSig, cd + 4);
  b[cd2 + 46] = 'a';
  npz_error(b, "zip central directory");
}

TEST_CASE("npz: bad deflate streams") {
  const std::vector<uint8_t> good = good_npz(true);
  const size_t local = find_sig(good, kLocalSig);
  const size_t data =
      local + 30 + (good[local + 26] | good[local + 27] << 8) + (good[local + 28] | good[local + 29] << 8);
  std::vector<uint8_t> b = good;
  b[data] = 0xFF;  // first block header: invalid block type 3
  npz_error(b, "deflate");
  b = good;
  for (size_t i = data + 10; i < data + 40; ++i) b[i] ^= 0x5A;  // garbage in the middle of the stream
  require_format_error([&] { (void)open_npz_memory(b, "bad.npz").read("a"); }, "bad.npz",
                       "");  // deflate error or CRC mismatch
  // Stream cut short: declare a smaller compressed size in the central directory.
  b = good;
  const size_t cd = find_sig(b, kCentralSig);
  put32(b, cd + 20, get32(b, cd + 20) / 2);
  npz_error(b, "deflate");
}

TEST_CASE("npz: entry sizes that lie") {
  // Stored member whose uncompressed size differs from its compressed size.
  std::vector<uint8_t> b = good_npz(false);
  size_t cd = find_sig(b, kCentralSig);
  put32(b, cd + 24, get32(b, cd + 24) + 1);
  npz_error(b, "zip entry");
  // Stored member whose size runs past the member area.
  b = good_npz(false);
  cd = find_sig(b, kCentralSig);
  put32(b, cd + 20, get32(b, cd + 20) + 100000);
  put32(b, cd + 24, get32(b, cd + 24) + 100000);
  npz_error(b, "zip entry");
  // Deflate member declaring 2 GiB from a few hundred bytes: refused before allocating.
  b = good_npz(true);
  cd = find_sig(b, kCentralSig);
  put32(b, cd + 24, 0x7FFFFFFF);
  npz_error(b, "zip entry");
  // Deflate member declaring a little more (or less) than the stream holds.
  b = good_npz(true);
  cd = find_sig(b, kCentralSig);
  put32(b, cd + 24, get32(b, cd + 24) + 10);
  npz_error(b, "deflate");
  b = good_npz(true);
  cd = find_sig(b, kCentralSig);
  put32(b, cd + 24, get32(b, cd + 24) - 10);
  npz_error(b, "deflate");
  // CRC mismatch.
  b = good_npz(false);
  cd = find_sig(b, kCentralSig);
  put32(b, cd + 16, get32(b, cd + 16) ^ 1);
  npz_error(b, "zip entry");
}

TEST_CASE("npz: a member that is not a valid .npy names the member") {
  std::vector<uint8_t> b = good_npz(false);
  const size_t local = find_sig(b, kLocalSig);
  const size_t data = local + 30 + (b[local + 26] | b[local + 27] << 8) + (b[local + 28] | b[local + 29] << 8);
  b[data + 1] = 'X';  // magic of member a.npy (the CRC then mismatches first: fix it up)
  const size_t cd = find_sig(b, kCentralSig);
  const uint32_t size = get32(b, cd + 24);
  uint32_t crc = 0xFFFFFFFFu;  // CRC-32 (IEEE, reflected) of the edited member
  for (size_t i = data; i < data + size; ++i) {
    crc ^= b[i];
    for (int k = 0; k < 8; ++k) crc = (crc >> 1) ^ (0xEDB88320u & (0u - (crc & 1u)));
  }
  put32(b, cd + 16, ~crc);
  put32(b, local + 14, ~crc);
  require_format_error([&] { (void)open_npz_memory(b, "bad.npz").read("a"); }, "bad.npz:a.npy", "magic");
}

// ------------------------------------------------------------------------------- manifest, weights

namespace {

std::string minimal_manifest(const std::string& tensors_json, const std::string& extra = "") {
  return "{\"format\": \"stacom-weights\", \"format_version\": 1, \"architecture\": \"a\", \"tensors\": " +
         tensors_json + extra + "}";
}

void manifest_error(const std::string& text, const std::string& field) {
  CAPTURE(text);
  require_format_error([&] { parse_manifest(text, "m.json"); }, "m.json", field);
}

}  // namespace

TEST_CASE("manifest: malformed JSON and schema violations") {
  manifest_error("{\"format\": ", "manifest.json");
  manifest_error("[1, 2]", "manifest.json");
  manifest_error(std::string(100, '[') + std::string(100, ']'), "manifest.json");
  manifest_error("{\"format_version\": 1, \"architecture\": \"a\", \"tensors\": []}", "format");
  manifest_error("{\"format\": \"other\", \"format_version\": 1, \"architecture\": \"a\", \"tensors\": []}", "format");
  manifest_error("{\"format\": \"stacom-weights\", \"format_version\": 2, \"architecture\": \"a\", \"tensors\": []}",
                 "format_version");
  manifest_error("{\"format\": \"stacom-weights\", \"format_version\": 1, \"architecture\": \"\", \"tensors\": []}",
                 "architecture");
  manifest_error(minimal_manifest("{}"), "tensors");
  manifest_error(minimal_manifest("[]", ", \"normalization\": {}"), "normalization");  // typo: unknown key
  manifest_error(minimal_manifest("[]", ", \"config\": [1]"), "config");
  manifest_error(minimal_manifest("[{\"name\": \"w\", \"shape\": [2], \"dtype\": \"float32\", \"x\": 1}]"),
                 "tensors[0].x");
  manifest_error(minimal_manifest("[{\"shape\": [2], \"dtype\": \"float32\"}]"), "tensors[0].name");
  manifest_error(minimal_manifest("[{\"name\": \"a/b\", \"shape\": [2], \"dtype\": \"float32\"}]"),
                 "tensors[a/b].name");
  manifest_error(minimal_manifest("[{\"name\": \"w\", \"shape\": [-1], \"dtype\": \"float32\"}]"), "tensors[w].shape");
  manifest_error(minimal_manifest("[{\"name\": \"w\", \"shape\": [2.5], \"dtype\": \"float32\"}]"), "tensors[w].shape");
  manifest_error(
      minimal_manifest(
          "[{\"name\": \"w\", \"shape\": [4611686018427387904, 4611686018427387904], \"dtype\": \"float32\"}]"),
      "tensors[w].shape");
  manifest_error(minimal_manifest("[{\"name\": \"w\", \"shape\": [2], \"dtype\": \"float8\"}]"), "tensors[w].dtype");
  manifest_error(minimal_manifest("[{\"name\": \"w\", \"shape\": [2], \"dtype\": \"float32\"}, {\"name\": \"w\", "
                                  "\"shape\": [2], \"dtype\": \"float32\"}]"),
                 "tensors[w].name");
  manifest_error(minimal_manifest("[]", ", \"normalisation\": {\"mean\": \"absent\"}"), "normalisation.mean");
  manifest_error(minimal_manifest("[]", ", \"bps\": {\"basis\": 3}"), "bps.basis");
}

TEST_CASE("weights: missing tensor, wrong shape, wrong dtype, storage that disagrees with the manifest") {
  const std::string dir = test::temp_dir("bad_weights");
  const std::string path = dir + "/w";
  Manifest m;
  m.architecture = "test-mlp";
  NamedArrays tensors;
  tensors.emplace_back("fc.weight", test_weight_array(1, "fc.weight", {3, 4}));
  tensors.emplace_back("fc.bias", test_weight_array(1, "fc.bias", {3}));
  write_weights(path, m, tensors, false);
  const WeightsFile w = WeightsFile::open(path);
  // The FIRST mismatch is named: fc.weight is fine, the second expected tensor is missing.
  require_format_error(
      [&] {
        w.validate(
            {{"fc.weight", {3, 4}, DType::f32}, {"fc2.weight", {3, 4}, DType::f32}, {"fc.bias", {9}, DType::f32}});
      },
      path, "fc2.weight");
  require_format_error([&] { w.validate({{"fc.weight", {4, 3}, DType::f32}}); }, path, "fc.weight");
  require_format_error([&] { w.validate({{"fc.bias", {3}, DType::i64}}); }, path, "fc.bias");
  try {
    w.validate({{"fc.weight", {4, 3}, DType::f32}});
  } catch (const FormatError& e) {
    const std::string msg = e.what();
    CHECK(msg.find("expected (4, 3)") != std::string::npos);
    CHECK(msg.find("got (3, 4)") != std::string::npos);
  }
  require_format_error([&] { (void)w.load("nope"); }, path, "nope");
  // Storage that disagrees with the manifest: a tensor file replaced by one of another shape, or deleted.
  write_npy(path + "/fc.bias.npy", test_weight_array(1, "fc.bias", {4}));
  require_format_error([&] { (void)w.load("fc.bias"); }, path, "fc.bias");
  fs::remove(path + "/fc.bias.npy");
  require_format_error([&] { w.validate({{"fc.bias", {3}, DType::f32}}); }, path, "fc.bias");
  require_format_error([&] { w.verify_storage(); }, path, "fc.bias");
  // A manifest with an unknown dtype name, in a folder.
  std::ofstream(path + "/manifest.json") << minimal_manifest(
      "[{\"name\": \"fc.weight\", \"shape\": [3, 4], \"dtype\": \"half\"}]");
  require_format_error([&] { WeightsFile::open(path); }, path + "/manifest.json", "tensors[fc.weight].dtype");
  // Folder without a manifest; path that does not exist; .npz without the manifest entry.
  fs::remove(path + "/manifest.json");
  require_format_error([&] { WeightsFile::open(path); }, path, "manifest.json");
  require_format_error([&] { WeightsFile::open(dir + "/absent"); }, "absent", "file");
  std::map<std::string, NpyArray> entries;
  entries["fc.weight"] = tensors[0].second;
  write_npz(dir + "/nomanifest.npz", entries);
  require_format_error([&] { WeightsFile::open(dir + "/nomanifest.npz"); }, "nomanifest.npz", "manifest.json");
  // Manifest entry that is not uint8 text.
  entries["manifest.json"] = tensors[0].second;
  write_npz(dir + "/floatmanifest.npz", entries);
  require_format_error([&] { WeightsFile::open(dir + "/floatmanifest.npz"); }, "floatmanifest.npz", "manifest.json");
}
