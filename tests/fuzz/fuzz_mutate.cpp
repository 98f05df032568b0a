// tests/fuzz/fuzz_mutate.cpp — see fuzz_mutate.h.
#include "tests/fuzz/fuzz_mutate.h"

#include <zlib.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstring>
#include <limits>
#include <string>
#include <string_view>
#include <utility>

namespace stacom::fuzz {

namespace {

const uint32_t kInteresting[] = {0,      1,          0x7F,        0x80,        0xFF, 0x7FFF, 0x8000,
                                 0xFFFF, 0x7FFFFFFF, 0x80000000u, 0xFFFFFFFFu, 64,   1000};

void write_le(Bytes& b, size_t at, uint32_t v, int bytes) {
  for (int k = 0; k < bytes && at + k < b.size(); ++k) b[at + k] = uint8_t(v >> (8 * k));
}

// ------------------------------------------------------------------------------------------- any bytes

// The format-blind edits, numbered 0..kByteEdits-1.
constexpr size_t kByteEdits = 6;
void byte_edit(Bytes& b, Rng& rng, size_t which) {
  switch (which) {
    case 0:  // flip 1-4 bits
      for (int k = 1 + int(rng.below(4)); k > 0 && !b.empty(); --k)
        b[rng.below(b.size())] ^= uint8_t(1u << rng.below(8));
      break;
    case 1:  // truncate
      b.resize(rng.below(b.size() + 1));
      break;
    case 2: {  // insert random bytes
      const size_t at = rng.below(b.size() + 1);
      Bytes ins(1 + rng.below(16));
      for (uint8_t& x : ins) x = uint8_t(rng.next());
      b.insert(b.begin() + ptrdiff_t(at), ins.begin(), ins.end());
      break;
    }
    case 3: {  // delete a range
      if (b.empty()) break;
      const size_t at = rng.below(b.size());
      const size_t n = std::min(b.size() - at, 1 + rng.below(32));
      b.erase(b.begin() + ptrdiff_t(at), b.begin() + ptrdiff_t(at + n));
      break;
    }
    case 4:  // an interesting integer over 1, 2 or 4 bytes
      if (!b.empty())
        write_le(b, rng.below(b.size()), kInteresting[rng.below(std::size(kInteresting))], 1 << rng.below(3));
      break;
    default: {  // duplicate a chunk (repeated records, overlapping data)
      if (b.size() < 2) break;
      const size_t from = rng.below(b.size());
      const size_t n = std::min(b.size() - from, 1 + rng.below(64));
      const Bytes chunk(b.begin() + ptrdiff_t(from), b.begin() + ptrdiff_t(from + n));
      b.insert(b.begin() + ptrdiff_t(rng.below(b.size() + 1)), chunk.begin(), chunk.end());
      break;
    }
  }
}

// ------------------------------------------------------------------------------------------- .npy / .npz

void npy_header_edit(Bytes& b, Rng& rng) {  // a digit, a descr letter or a quote inside the first 128 bytes
  const size_t limit = std::min<size_t>(b.size(), 128);
  std::vector<size_t> spots;
  for (size_t i = 8; i < limit; ++i)
    if ((b[i] >= '0' && b[i] <= '9') || b[i] == '<' || b[i] == '\'' || b[i] == ',' || b[i] == 'f' || b[i] == '(')
      spots.push_back(i);
  if (spots.empty()) return;
  const char repl[] = "0123456789>|=<'\",()fiubOT ";
  b[spots[rng.below(spots.size())]] = uint8_t(repl[rng.below(sizeof(repl) - 1)]);
}

void zip_field_edit(Bytes& b, Rng& rng) {  // a size/offset/count field right after a "PK" signature
  std::vector<size_t> sigs;
  for (size_t i = 0; i + 4 <= b.size(); ++i)
    if (b[i] == 'P' && b[i + 1] == 'K' && b[i + 2] <= 8) sigs.push_back(i);
  if (sigs.empty()) return;
  const size_t at = sigs[rng.below(sigs.size())] + 4 + 2 * rng.below(22);
  write_le(b, at, kInteresting[rng.below(std::size(kInteresting))], rng.below(2) ? 4 : 2);
}

// The weights replay's mix, unchanged: the six byte edits and the two .npy/.zip edits, evenly.
void npy_edit(Bytes& b, Rng& rng) {
  const size_t which = rng.below(8);
  if (which == 5)
    npy_header_edit(b, rng);
  else if (which == 6)
    zip_field_edit(b, rng);
  else
    byte_edit(b, rng, which == 7 ? 5 : which);
}

// ------------------------------------------------------------------------------------------- text

// Spans [begin, end) of the numbers (an optional sign, digits, '.', exponent) in a text.
std::vector<std::pair<size_t, size_t>> number_spans(const Bytes& b, size_t from = 0, size_t to = SIZE_MAX) {
  std::vector<std::pair<size_t, size_t>> spans;
  to = std::min(to, b.size());
  for (size_t i = from; i < to;) {
    const bool digit = b[i] >= '0' && b[i] <= '9';
    const bool starts = digit || ((b[i] == '-' || b[i] == '+') && i + 1 < to && b[i + 1] >= '0' && b[i + 1] <= '9');
    if (!starts || (i > from && (std::isalnum(b[i - 1]) || b[i - 1] == '.'))) {
      ++i;
      continue;
    }
    size_t j = i + 1;
    while (j < to && ((b[j] >= '0' && b[j] <= '9') || b[j] == '.' || b[j] == 'e' || b[j] == 'E' ||
                      ((b[j] == '-' || b[j] == '+') && (b[j - 1] == 'e' || b[j - 1] == 'E'))))
      ++j;
    spans.push_back({i, j});
    i = j;
  }
  return spans;
}

void replace(Bytes& b, size_t begin, size_t end, std::string_view with) {
  b.erase(b.begin() + ptrdiff_t(begin), b.begin() + ptrdiff_t(end));
  b.insert(b.begin() + ptrdiff_t(begin), with.begin(), with.end());
}

void insert_text(Bytes& b, size_t at, std::string_view text) {
  b.insert(b.begin() + ptrdiff_t(at), text.begin(), text.end());
}

// Start offsets of the lines of a text.
std::vector<size_t> line_starts(const Bytes& b) {
  std::vector<size_t> starts{0};
  for (size_t i = 0; i < b.size(); ++i)
    if (b[i] == '\n' && i + 1 < b.size()) starts.push_back(i + 1);
  return starts;
}

size_t line_end(const Bytes& b, size_t start) {
  size_t e = start;
  while (e < b.size() && b[e] != '\n') ++e;
  return e;
}

// ------------------------------------------------------------------------------------------- OBJ

const char* const kObjNumbers[] = {"0",
                                   "-0",
                                   "1",
                                   "-1",
                                   "2",
                                   "3",
                                   "-4",
                                   "7",
                                   "2147483647",
                                   "2147483648",
                                   "-2147483648",
                                   "-2147483649",
                                   "4294967296",
                                   "9223372036854775807",
                                   "-9223372036854775808",
                                   "99999999999999999999",
                                   "nan",
                                   "NaN",
                                   "-nan",
                                   "inf",
                                   "-inf",
                                   "1e308",
                                   "1e309",
                                   "-1e400",
                                   "4.9e-324",
                                   "1e-400",
                                   "0x10",
                                   "1.5",
                                   "+",
                                   "-",
                                   ".",
                                   "1e",
                                   "",
                                   "1/2"};
const char* const kObjLines[] = {"f 1 2",
                                 "f 1",
                                 "f",
                                 "f 1 2 3 4 5 6 7 8",
                                 "f 1/1 2/2 3/3",
                                 "f 1//1 2//1 3//1",
                                 "f 1/1/1 2/1/1 3/1/1",
                                 "f 0 1 2",
                                 "f -1 -2 -3",
                                 "f -1000 1 2",
                                 "f 1 2 2147483648",
                                 "f 1/2/3/4 1 2",
                                 "f 1// 2// 3//",
                                 "f /1 /2 /3",
                                 "f 1 1 1",
                                 "v nan 0 0",
                                 "v 1e400 0 0",
                                 "v 1 2",
                                 "v 0 0 0",
                                 "v 1 0 0 1 0 0 1",
                                 "vn 0 0 0",
                                 "vn nan 1 0",
                                 "vt 0.5",
                                 "vt",
                                 "o",
                                 "g a b",
                                 "s off",
                                 "usemtl",
                                 "mtllib a.mtl",
                                 "l 1 2 3",
                                 "#",
                                 "\r",
                                 "\t\t"};

void obj_edit(Bytes& b, Rng& rng) {
  switch (rng.below(6)) {
    case 0: {  // a number replaced
      const auto spans = number_spans(b);
      if (spans.empty()) break;
      const auto [begin, end] = spans[rng.below(spans.size())];
      replace(b, begin, end, rng.pick(kObjNumbers));
      break;
    }
    case 1: {  // a line inserted
      const auto starts = line_starts(b);
      insert_text(b, starts[rng.below(starts.size())], std::string(rng.pick(kObjLines)) + "\n");
      break;
    }
    case 2: {  // a face cut to its first one or two corners
      std::vector<size_t> faces;
      for (size_t s : line_starts(b))
        if (s + 1 < b.size() && b[s] == 'f' && b[s + 1] == ' ') faces.push_back(s);
      if (faces.empty()) break;
      const size_t start = faces[rng.below(faces.size())], end = line_end(b, start);
      size_t cut = start + 1;
      for (int corners = 0, keep = 1 + int(rng.below(2)); cut < end && corners <= keep; ++cut)
        if (b[cut] == ' ' && cut + 1 < end && b[cut + 1] != ' ') ++corners;
      b.erase(b.begin() + ptrdiff_t(cut - 1), b.begin() + ptrdiff_t(end));
      break;
    }
    case 3: {  // a face corner's index made out of range, negative or huge
      const auto spans = number_spans(b);
      std::vector<std::pair<size_t, size_t>> in_faces;
      for (const auto& s : spans) {
        size_t line = s.first;
        while (line > 0 && b[line - 1] != '\n') --line;
        if (b[line] == 'f') in_faces.push_back(s);
      }
      if (in_faces.empty()) break;
      const auto [begin, end] = in_faces[rng.below(in_faces.size())];
      const char* const indices[] = {"0",      "-1",         "-99",         "99",
                                     "100000", "2147483647", "-2147483648", "9223372036854775807"};
      replace(b, begin, end, rng.pick(indices));
      break;
    }
    case 4: {  // a line duplicated somewhere else
      const auto starts = line_starts(b);
      const size_t s = starts[rng.below(starts.size())], e = std::min(b.size(), line_end(b, s) + 1);
      const Bytes line(b.begin() + ptrdiff_t(s), b.begin() + ptrdiff_t(e));
      const auto again = line_starts(b);
      b.insert(b.begin() + ptrdiff_t(again[rng.below(again.size())]), line.begin(), line.end());
      break;
    }
    default: {  // a line deleted
      const auto starts = line_starts(b);
      const size_t s = starts[rng.below(starts.size())], e = std::min(b.size(), line_end(b, s) + 1);
      b.erase(b.begin() + ptrdiff_t(s), b.begin() + ptrdiff_t(e));
      break;
    }
  }
}

// ------------------------------------------------------------------------------------------- glTF JSON

const char* const kJsonNumbers[] = {"0",
                                    "-1",
                                    "1",
                                    "2",
                                    "3",
                                    "4",
                                    "5",
                                    "6",
                                    "7",
                                    "12",
                                    "255",
                                    "256",
                                    "65535",
                                    "65536",
                                    "2147483647",
                                    "2147483648",
                                    "-2147483648",
                                    "4294967295",
                                    "4294967296",
                                    "9007199254740993",
                                    "18446744073709551615",
                                    "18446744073709551616",
                                    "1e300",
                                    "-1e300",
                                    "1e400",
                                    "0.5",
                                    "-0.0",
                                    "1e-300",
                                    "5120",
                                    "5121",
                                    "5122",
                                    "5123",
                                    "5124",
                                    "5125",
                                    "5126",
                                    "34962",
                                    "34963",
                                    "null",
                                    "true",
                                    "\"1\"",
                                    "[]",
                                    "{}"};
const char* const kAccessorTypes[] = {"\"SCALAR\"", "\"VEC2\"", "\"VEC3\"", "\"VEC4\"", "\"MAT2\"",
                                      "\"MAT3\"",   "\"MAT4\"", "\"vec3\"", "\"\"",     "3"};
const char* const kJsonInserts[] = {
    "\"byteStride\": 4, ",
    "\"byteStride\": 252, ",
    "\"byteStride\": 0, ",
    "\"byteOffset\": 4, ",
    "\"byteOffset\": 4294967295, ",
    "\"count\": 0, ",
    "\"count\": 4294967295, ",
    ("\"sparse\": {\"count\": 1, \"indices\": {\"bufferView\": 0, \"componentType\": 5123}, "
     "\"values\": {\"bufferView\": 0}}, "),
    "\"normalized\": true, ",
    "\"mode\": 5, ",
    "\"mode\": 6, ",
    "\"mode\": 0, ",
    "\"indices\": 0, ",
    "\"children\": [0], ",
    "\"children\": [99], ",
    "\"mesh\": 99, ",
    "\"matrix\": [0,0,0,0, 0,0,0,0, 0,0,0,0, 0,0,0,0], ",
    "\"rotation\": [0, 0, 0, 0], ",
    "\"scale\": [1e308, 1e308, 1e308], ",
    "\"translation\": [1, 2], ",
    "\"uri\": \"buffer.bin\", ",
    "\"uri\": \"missing.bin\", ",
    "\"uri\": \"../../../../../../dev/null\", ",
    "\"uri\": \"data:application/octet-stream;base64,AAAA\", ",
    "\"uri\": \"data:;base64,\", ",
    "\"extensionsUsed\": [\"KHR_draco_mesh_compression\"], ",
    "\"extensionsRequired\": [\"KHR_mesh_quantization\"], "};
const char* const kBase64Edits[] = {"=", "==", "A", "*", "\\u0000", "\\\"", "AAAAAAAAAAAAAAAA", ""};

std::vector<size_t> find_all(const Bytes& b, std::string_view what, size_t from = 0, size_t to = SIZE_MAX) {
  std::vector<size_t> at;
  to = std::min(to, b.size());
  for (size_t i = from; i + what.size() <= to; ++i)
    if (std::memcmp(&b[i], what.data(), what.size()) == 0) at.push_back(i);
  return at;
}

// Edits inside [from, to) of a JSON text (the whole .gltf, or a GLB's JSON chunk).
void json_edit(Bytes& b, Rng& rng, size_t from, size_t to) {
  to = std::min(to, b.size());
  switch (rng.below(6)) {
    case 0:
    case 1: {  // a number replaced (counts, offsets, lengths, indices, component types, modes)
      const auto spans = number_spans(b, from, to);
      if (spans.empty()) break;
      const auto [begin, end] = spans[rng.below(spans.size())];
      replace(b, begin, end, rng.pick(kJsonNumbers));
      break;
    }
    case 2: {  // an accessor type replaced
      std::vector<size_t> types;
      for (const char* t : {"\"SCALAR\"", "\"VEC3\"", "\"VEC2\"", "\"VEC4\""})
        for (size_t at : find_all(b, t, from, to)) types.push_back(at);
      if (types.empty()) break;
      const size_t at = types[rng.below(types.size())];
      size_t end = at + 1;
      while (end < b.size() && b[end] != '"') ++end;
      replace(b, at, end + 1, rng.pick(kAccessorTypes));
      break;
    }
    case 3: {  // a member inserted right after an object's opening brace
      const auto braces = find_all(b, "{", from, to);
      if (braces.empty()) break;
      insert_text(b, braces[rng.below(braces.size())] + 1, rng.pick(kJsonInserts));
      break;
    }
    case 4: {  // a data URI's base64 payload cut or spoilt
      const auto uris = find_all(b, "base64,", from, to);
      if (uris.empty()) break;
      const size_t start = uris[rng.below(uris.size())] + 7;
      size_t end = start;
      while (end < b.size() && b[end] != '"') ++end;
      const size_t at = start + rng.below(end - start + 1);
      if (rng.below(2))
        replace(b, at, end, rng.pick(kBase64Edits));
      else
        insert_text(b, at, rng.pick(kBase64Edits));
      break;
    }
    default: {  // a value's array or object emptied
      const auto opens = find_all(b, "[", from, to);
      if (opens.empty()) break;
      const size_t start = opens[rng.below(opens.size())] + 1;
      int depth = 1;
      size_t end = start;
      while (end < b.size() && depth > 0) {
        if (b[end] == '[') ++depth;
        if (b[end] == ']') --depth;
        ++end;
      }
      if (depth == 0) b.erase(b.begin() + ptrdiff_t(start), b.begin() + ptrdiff_t(end - 1));
      break;
    }
  }
}

// ------------------------------------------------------------------------------------------- GLB

uint32_t le32(const Bytes& b, size_t at) {
  uint32_t v = 0;
  for (int k = 0; k < 4 && at + k < b.size(); ++k) v |= uint32_t(b[at + k]) << (8 * k);
  return v;
}

void glb_edit(Bytes& b, Rng& rng) {
  const bool framed = b.size() >= 20 && std::memcmp(b.data(), "glTF", 4) == 0 && 20 + uint64_t(le32(b, 12)) <= b.size();
  switch (rng.below(framed ? 4 : 1)) {
    case 0: {  // a header or chunk-header field: magic, version, total length, chunk lengths and types
      const uint32_t json_length = le32(b, 12);
      std::vector<size_t> fields = {0, 4, 8, 12, 16};
      if (framed && 20 + uint64_t(json_length) + 8 <= b.size())
        fields.insert(fields.end(), {20 + json_length, 24 + json_length});
      const size_t at = fields[rng.below(fields.size())];
      const uint32_t values[] = {0,
                                 1,
                                 2,
                                 3,
                                 4,
                                 8,
                                 12,
                                 0x7FFFFFFFu,
                                 0xFFFFFFFFu,
                                 0xFFFFFFF8u,
                                 0x46546C67u /* glTF */,
                                 0x4E4F534Au /* JSON */,
                                 0x004E4942u /* BIN */,
                                 uint32_t(b.size()),
                                 uint32_t(b.size() + 8),
                                 uint32_t(b.size() - std::min<size_t>(b.size(), 8)),
                                 le32(b, at) + 4,
                                 le32(b, at) - 4};
      write_le(b, at, rng.pick(values), 4);
      break;
    }
    default: {  // the JSON chunk edited, then every length made consistent again (the BIN chunk kept)
      const uint32_t json_length = le32(b, 12);
      Bytes json(b.begin() + 20, b.begin() + 20 + ptrdiff_t(json_length));
      const Bytes rest(b.begin() + 20 + ptrdiff_t(json_length), b.end());
      json_edit(json, rng, 0, json.size());
      while (json.size() % 4) json.push_back(' ');
      Bytes out(b.begin(), b.begin() + 20);
      out.insert(out.end(), json.begin(), json.end());
      out.insert(out.end(), rest.begin(), rest.end());
      write_le(out, 12, uint32_t(json.size()), 4);
      write_le(out, 8, uint32_t(out.size()), 4);
      b = std::move(out);
      break;
    }
  }
}

// ------------------------------------------------------------------------------------------- .npz members

struct Member {
  std::string name;
  bool deflate = false;
  bool zip64 = false;  // the member had ZIP64 extra fields (as NumPy's savez writes them); kept on re-packing
  Bytes data;          // uncompressed
};

uint16_t le16(const uint8_t* p) { return uint16_t(p[0] | p[1] << 8); }
uint32_t le32p(const uint8_t* p) {
  return uint32_t(p[0]) | uint32_t(p[1]) << 8 | uint32_t(p[2]) << 16 | uint32_t(p[3]) << 24;
}
void put16(Bytes& o, uint32_t v) { o.push_back(uint8_t(v)), o.push_back(uint8_t(v >> 8)); }
void put32(Bytes& o, uint32_t v) { put16(o, v & 0xFFFF), put16(o, v >> 16); }
void put64(Bytes& o, uint64_t v) { put32(o, uint32_t(v)), put32(o, uint32_t(v >> 32)); }

bool inflate_raw(const uint8_t* in, size_t n, size_t expected, Bytes& out) {
  if (expected > (size_t(1) << 24)) return false;
  out.assign(expected, 0);
  z_stream zs{};
  if (inflateInit2(&zs, -MAX_WBITS) != Z_OK) return false;
  zs.next_in = const_cast<uint8_t*>(in);
  zs.avail_in = uInt(n);
  zs.next_out = out.data();
  zs.avail_out = uInt(out.size());
  const int rc = inflate(&zs, Z_FINISH);
  const bool ok = rc == Z_STREAM_END && zs.total_out == expected;
  inflateEnd(&zs);
  return ok;
}

Bytes deflate_raw(const Bytes& in) {
  z_stream zs{};
  if (deflateInit2(&zs, 6, Z_DEFLATED, -MAX_WBITS, 8, Z_DEFAULT_STRATEGY) != Z_OK) return {};
  Bytes out(deflateBound(&zs, uLong(in.size())) + 16);
  zs.next_in = const_cast<uint8_t*>(in.data());
  zs.avail_in = uInt(in.size());
  zs.next_out = out.data();
  zs.avail_out = uInt(out.size());
  deflate(&zs, Z_FINISH);
  out.resize(zs.total_out);
  deflateEnd(&zs);
  return out;
}

// The members of a simple archive (local headers in a row, sizes in them, stored or deflate: what NumPy and
// the seeds write); false for anything else.
bool unpack_zip(const Bytes& b, std::vector<Member>& members) {
  members.clear();
  size_t pos = 0;
  while (pos + 30 <= b.size() && le32p(&b[pos]) == 0x04034b50u) {
    const uint8_t* h = &b[pos];
    const uint16_t flags = le16(h + 6), method = le16(h + 8);
    uint64_t csize = le32p(h + 18), usize = le32p(h + 22);
    const size_t name_len = le16(h + 26), extra_len = le16(h + 28);
    if ((flags & 0x0009) || (method != 0 && method != 8) || pos + 30 + name_len + extra_len > b.size()) return false;
    Member m;
    m.name.assign(reinterpret_cast<const char*>(h + 30), name_len);
    m.deflate = method == 8;
    const uint8_t* x = h + 30 + name_len;
    for (size_t k = 0; k + 4 <= extra_len;) {
      const uint16_t id = le16(x + k), len = le16(x + k + 2);
      if (id == 0x0001 && k + 4 + len <= extra_len) {
        m.zip64 = true;
        const uint8_t* v = x + k + 4;
        size_t left = len;
        if (usize == 0xFFFFFFFFu && left >= 8)
          usize = uint64_t(le32p(v)) | uint64_t(le32p(v + 4)) << 32, v += 8, left -= 8;
        if (csize == 0xFFFFFFFFu && left >= 8) csize = uint64_t(le32p(v)) | uint64_t(le32p(v + 4)) << 32;
      }
      k += 4 + len;
    }
    const size_t start = pos + 30 + name_len + extra_len;
    if (csize > b.size() - start) return false;
    if (m.deflate) {
      if (!inflate_raw(&b[start], size_t(csize), size_t(usize), m.data)) return false;
    } else {
      m.data.assign(b.begin() + ptrdiff_t(start), b.begin() + ptrdiff_t(start + csize));
    }
    members.push_back(std::move(m));
    pos = start + size_t(csize);
  }
  return !members.empty();
}

// The archive again, with right CRC-32s, sizes and offsets.
Bytes pack_zip(const std::vector<Member>& members) {
  Bytes out, central;
  bool any_zip64 = false;
  for (const Member& m : members) {
    const Bytes packed = m.deflate ? deflate_raw(m.data) : Bytes();
    const Bytes& data = m.deflate ? packed : m.data;
    const uint32_t crc = uint32_t(crc32(crc32(0L, Z_NULL, 0), m.data.data(), uInt(m.data.size())));
    const uint64_t offset = out.size();
    any_zip64 = any_zip64 || m.zip64;
    const uint16_t name_len = uint16_t(std::min<size_t>(m.name.size(), 0xFFFF));
    put32(out, 0x04034b50u);
    put16(out, m.zip64 ? 45 : 20);
    put16(out, 0);
    put16(out, m.deflate ? 8 : 0);
    put32(out, 0x00210000u);  // 1980-01-01 00:00
    put32(out, crc);
    put32(out, m.zip64 ? 0xFFFFFFFFu : uint32_t(data.size()));
    put32(out, m.zip64 ? 0xFFFFFFFFu : uint32_t(m.data.size()));
    put16(out, name_len);
    put16(out, m.zip64 ? 20 : 0);
    out.insert(out.end(), m.name.begin(), m.name.begin() + name_len);
    if (m.zip64) {
      put16(out, 0x0001), put16(out, 16);
      put64(out, m.data.size()), put64(out, data.size());
    }
    out.insert(out.end(), data.begin(), data.end());
    put32(central, 0x02014b50u);
    put16(central, m.zip64 ? 45 : 20);
    put16(central, m.zip64 ? 45 : 20);
    put16(central, 0);
    put16(central, m.deflate ? 8 : 0);
    put32(central, 0x00210000u);
    put32(central, crc);
    put32(central, m.zip64 ? 0xFFFFFFFFu : uint32_t(data.size()));
    put32(central, m.zip64 ? 0xFFFFFFFFu : uint32_t(m.data.size()));
    put16(central, name_len);
    put16(central, m.zip64 ? 28 : 0);
    put16(central, 0), put16(central, 0), put16(central, 0);
    put32(central, 0);
    put32(central, m.zip64 ? 0xFFFFFFFFu : uint32_t(offset));
    central.insert(central.end(), m.name.begin(), m.name.begin() + name_len);
    if (m.zip64) {
      put16(central, 0x0001), put16(central, 24);
      put64(central, m.data.size()), put64(central, data.size()), put64(central, offset);
    }
  }
  const uint64_t cd_offset = out.size(), cd_size = central.size(), count = members.size();
  out.insert(out.end(), central.begin(), central.end());
  if (any_zip64) {
    const uint64_t z64 = out.size();
    put32(out, 0x06064b50u), put64(out, 44), put16(out, 45), put16(out, 45), put32(out, 0), put32(out, 0);
    put64(out, count), put64(out, count), put64(out, cd_size), put64(out, cd_offset);
    put32(out, 0x07064b50u), put32(out, 0), put64(out, z64), put32(out, 1);
  }
  put32(out, 0x06054b50u), put16(out, 0), put16(out, 0);
  put16(out, any_zip64 ? 0xFFFF : uint32_t(count)), put16(out, any_zip64 ? 0xFFFF : uint32_t(count));
  put32(out, any_zip64 ? 0xFFFFFFFFu : uint32_t(cd_size)), put32(out, any_zip64 ? 0xFFFFFFFFu : uint32_t(cd_offset));
  put16(out, 0);
  return out;
}

// One element of a .npy's data overwritten by a value that is interesting for its dtype: NaN, infinities,
// values past float32's range, -0, 0 and ±1 for floats; -1, 0, the limits and small indices for integers.
void npy_value_edit(Bytes& b, Rng& rng) {
  if (b.size() < 12 || std::memcmp(b.data(), "\x93NUMPY", 6) != 0) return;
  const size_t header_end = b[6] == 1 ? 10 + size_t(le16(&b[8])) : 12 + size_t(le32p(&b[8]));
  if (header_end >= b.size()) return;
  const std::string_view header(reinterpret_cast<const char*>(&b[10]), std::min(header_end, b.size()) - 10);
  const size_t d = header.find("'descr': '");
  if (d == std::string_view::npos || d + 13 > header.size()) return;
  const char order = header[d + 10], kind = header[d + 11];
  const int size = header[d + 12] - '0';
  if (size != 1 && size != 2 && size != 4 && size != 8) return;
  const size_t count = (b.size() - header_end) / size_t(size);
  if (count == 0) return;
  uint8_t value[8] = {};
  if (kind == 'f' && size == 8) {
    const double values[] = {std::numeric_limits<double>::quiet_NaN(),
                             INFINITY,
                             -INFINITY,
                             1e300,
                             -1e300,
                             3.5e38,
                             -3.5e38,
                             0.0,
                             -0.0,
                             1.0,
                             -1.0,
                             2.0,
                             0.5,
                             1e-310,
                             1.0001,
                             1e-5};
    std::memcpy(value, &rng.pick(values), 8);
  } else if (kind == 'f' && size == 4) {
    const float values[] = {std::numeric_limits<float>::quiet_NaN(),
                            INFINITY,
                            -INFINITY,
                            3.4e38f,
                            -3.4e38f,
                            0.f,
                            -0.f,
                            1.f,
                            -1.f,
                            2.f,
                            0.5f,
                            1e-40f,
                            1.0001f,
                            1e-5f};
    std::memcpy(value, &rng.pick(values), 4);
  } else if (kind == 'f' && size == 2) {
    const uint16_t values[] = {0x7E00, 0x7C00, 0xFC00, 0x7BFF, 0x0000, 0x8000, 0x3C00, 0xBC00, 0x0001};
    std::memcpy(value, &rng.pick(values), 2);
  } else {
    const int64_t values[] = {0,
                              1,
                              -1,
                              2,
                              3,
                              21,
                              22,
                              54,
                              55,
                              127,
                              255,
                              0x7FFF,
                              0xFFFF,
                              0x7FFFFFFF,
                              -0x80000000ll,
                              0xFFFFFFFFll,
                              std::numeric_limits<int64_t>::max(),
                              std::numeric_limits<int64_t>::min()};
    std::memcpy(value, &rng.pick(values), 8);
  }
  uint8_t* at = &b[header_end + rng.below(count) * size_t(size)];
  for (int k = 0; k < size; ++k) at[k] = order == '>' ? value[size - 1 - k] : value[k];
}

const char* const kMemberNames[] = {"obj_pose.npy",
                                    "points.npy",
                                    "valid.npy",
                                    "sampled_scores.npy",
                                    "v_template.npy",
                                    "f.npy",
                                    "J_regressor.npy",
                                    "kintree_table.npy",
                                    "weights.npy",
                                    "posedirs.npy",
                                    "shapedirs.npy",
                                    "hands_meanl.npy",
                                    "hands_meanr.npy",
                                    "hands_componentsl.npy",
                                    "hands_componentsr.npy",
                                    "manifest.json",
                                    "x",
                                    ".npy",
                                    ""};

// A member of an archive edited (its contents, its name, its compression, or members dropped and repeated),
// then the archive packed again so that the CRC-32s and sizes hold. False when `b` is not a simple archive.
bool member_edit(Bytes& b, Rng& rng, BlindMutator blind) {
  std::vector<Member> members;
  if (!unpack_zip(b, members)) return false;
  Member& m = members[rng.below(members.size())];
  switch (rng.below(8)) {
    case 0:
    case 1:
      npy_value_edit(m.data, rng);
      break;
    case 2:
      npy_header_edit(m.data, rng);
      break;
    case 3:
      if (blind) {
        const size_t size = m.data.size();
        m.data.resize(size * 2 + 64);
        m.data.resize(blind(m.data.data(), size, m.data.size()));
      } else {
        byte_edit(m.data, rng, rng.below(kByteEdits));
      }
      break;
    case 4:
      m.name = rng.pick(kMemberNames);
      break;
    case 5:
      m.deflate = !m.deflate;
      break;
    case 6:
      if (members.size() > 1) members.erase(members.begin() + ptrdiff_t(rng.below(members.size())));
      break;
    default: {
      const Member copy = m;
      members.insert(members.begin() + ptrdiff_t(rng.below(members.size() + 1)), copy);
      break;
    }
  }
  b = pack_zip(members);
  return true;
}

}  // namespace

void format_edit(Bytes& b, Rng& rng, Format format, BlindMutator blind) {
  switch (format) {
    case Format::weights:
      npy_edit(b, rng);
      break;
    case Format::npz:
      if (rng.below(4) != 0 && member_edit(b, rng, blind)) break;
      if (rng.below(2))
        npy_value_edit(b, rng);  // a bare .npy (the trajectory's)
      else
        npy_edit(b, rng);
      break;
    case Format::obj:
      obj_edit(b, rng);
      break;
    case Format::gltf:
      json_edit(b, rng, 0, b.size());
      break;
    case Format::glb:
      glb_edit(b, rng);
      break;
  }
}

Bytes mutate(const Bytes& seed, Rng& rng, Format format) {
  Bytes b = seed;
  const int rounds = 1 + int(rng.below(3));
  for (int r = 0; r < rounds; ++r) {
    // The weights mix is the replay's original one. The others take a share of their edits blind: a half, or
    // a quarter for archives, where a blind edit of a member's bytes mostly stops at its CRC-32.
    if (format == Format::weights || rng.below(format == Format::npz ? 4 : 2) != 0)
      format_edit(b, rng, format, nullptr);
    else
      byte_edit(b, rng, rng.below(kByteEdits));
  }
  return b;
}

}  // namespace stacom::fuzz
