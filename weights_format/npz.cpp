// weights_format/npz.cpp — the .npz reader (zip central directory, stored and deflate members,
// ZIP64) and writer.
//
// Zip facts from PKWARE's APPNOTE.TXT (sections 4.3.7 local header, 4.3.12 central directory header,
// 4.3.14–4.3.16 ZIP64 end records, 4.5.3 ZIP64 extra field). The central directory is the source of
// truth for sizes and offsets: NumPy's savez writes members through zipfile with force_zip64=True,
// so its local headers carry 0xFFFFFFFF sizes and a ZIP64 extra field, and streamed archives may
// carry sizes only in data descriptors. Deflate members are raw deflate streams (RFC 1951),
// inflated with zlib's inflateInit2(-MAX_WBITS).
#include <zlib.h>

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>

#include "weights_format/file_io.h"
#include "weights_format/npy.h"

namespace stacom::wf {

namespace {

constexpr uint32_t kLocalSig = 0x04034b50;
constexpr uint32_t kCentralSig = 0x02014b50;
constexpr uint32_t kEndSig = 0x06054b50;
constexpr uint32_t kZip64EndSig = 0x06064b50;
constexpr uint32_t kZip64LocatorSig = 0x07064b50;
constexpr size_t kEndSize = 22, kCentralSize = 46, kLocalSize = 30, kZip64EndSize = 56, kZip64LocatorSize = 20;
// Deflate cannot expand data more than about 1032:1 (RFC 1951: a 258-byte match costs at least
// 2 bits... zlib's technical notes give 1032:1), so a member claiming more is lying about its size.
constexpr uint64_t kMaxDeflateRatio = 1032;

uint16_t le16(const uint8_t* p) { return uint16_t(p[0] | p[1] << 8); }
uint32_t le32(const uint8_t* p) {
  return uint32_t(p[0]) | uint32_t(p[1]) << 8 | uint32_t(p[2]) << 16 | uint32_t(p[3]) << 24;
}
uint64_t le64(const uint8_t* p) { return uint64_t(le32(p)) | uint64_t(le32(p + 4)) << 32; }

struct Entry {
  std::string member;  // the zip member name ("weight.npy")
  uint16_t flags = 0, method = 0;
  uint32_t crc = 0;
  uint64_t compressed_size = 0, uncompressed_size = 0, local_offset = 0;
};

std::string key_of(const std::string& member) {
  if (member.size() > 4 && member.compare(member.size() - 4, 4, ".npy") == 0)
    return member.substr(0, member.size() - 4);
  return member;
}

}  // namespace

struct NpzReader::Impl {
  std::string name;  // path (or label of an in-memory archive) for error messages
  ReadLimits limits;
  bool in_memory = false;
  std::vector<uint8_t> memory;  // memory: (file_size,) the whole archive when in_memory
  uint64_t file_size = 0;
  uint64_t data_end = 0;  // members must lie before the central directory
  std::vector<std::string> order;
  std::map<std::string, Entry> entries;

  [[noreturn]] void fail(const std::string& field, const std::string& problem) const {
    throw FormatError(name, field, problem);
  }

  // Bytes [offset, offset + size) of the archive; `field` names what was being read.
  std::vector<uint8_t> read_range(uint64_t offset, uint64_t size, const std::string& field) const {
    if (offset > file_size || size > file_size - offset)
      fail(field, "needs bytes " + std::to_string(offset) + ".." + std::to_string(offset + size) + " of a " +
                      std::to_string(file_size) + "-byte archive (truncated or corrupt)");
    if (in_memory)
      return std::vector<uint8_t>(memory.begin() + ptrdiff_t(offset), memory.begin() + ptrdiff_t(offset + size));
    std::ifstream in(name, std::ios::binary);
    if (!in) fail(field, "cannot reopen the archive");
    std::vector<uint8_t> out(size);
    in.seekg(std::streamoff(offset));
    in.read(reinterpret_cast<char*>(out.data()), std::streamsize(size));
    if (!in || uint64_t(in.gcount()) != size) fail(field, "short read from the archive");
    return out;
  }

  void parse_directory();
  void parse_central_entries(const std::vector<uint8_t>& cd, uint64_t count);
  NpyArray read(const std::string& key) const;
};

void NpzReader::Impl::parse_directory() {
  if (file_size < kEndSize)
    fail("zip end record", "archive is " + std::to_string(file_size) + " bytes, too short for a zip file");
  // The end record is in the last 22 + 65535 (maximum comment) bytes; scan it backwards.
  const uint64_t tail_size = std::min<uint64_t>(file_size, kEndSize + 0xFFFF);
  const std::vector<uint8_t> tail = read_range(file_size - tail_size, tail_size, "zip end record");
  int64_t end_pos = -1;
  for (int64_t i = int64_t(tail_size - kEndSize); i >= 0; --i) {
    if (le32(&tail[size_t(i)]) == kEndSig && uint64_t(i) + kEndSize + le16(&tail[size_t(i) + 20]) <= tail_size) {
      end_pos = i;
      break;
    }
  }
  if (end_pos < 0) fail("zip end record", "not found (not a zip/.npz file, or truncated)");
  const uint8_t* e = &tail[size_t(end_pos)];
  const uint64_t end_offset = file_size - tail_size + uint64_t(end_pos);
  if (le16(e + 4) != 0 || le16(e + 6) != 0) fail("zip end record", "multi-disk archives are not supported");
  uint64_t count = le16(e + 10);
  uint64_t cd_size = le32(e + 12);
  uint64_t cd_offset = le32(e + 16);
  uint64_t records_start = end_offset;  // the first byte after the central directory's region
  if (count == 0xFFFF || cd_size == 0xFFFFFFFFu || cd_offset == 0xFFFFFFFFu) {
    // ZIP64: a locator right before the end record points at the ZIP64 end record.
    if (end_offset < kZip64LocatorSize) fail("zip64 locator", "missing before the end record");
    const std::vector<uint8_t> loc = read_range(end_offset - kZip64LocatorSize, kZip64LocatorSize, "zip64 locator");
    if (le32(loc.data()) != kZip64LocatorSig) fail("zip64 locator", "bad signature");
    const uint64_t z64_offset = le64(loc.data() + 8);
    if (z64_offset > end_offset - kZip64LocatorSize || end_offset - kZip64LocatorSize - z64_offset < kZip64EndSize)
      fail("zip64 end record", "offset " + std::to_string(z64_offset) + " out of range");
    const std::vector<uint8_t> z = read_range(z64_offset, kZip64EndSize, "zip64 end record");
    if (le32(z.data()) != kZip64EndSig) fail("zip64 end record", "bad signature");
    if (le32(z.data() + 16) != 0 || le32(z.data() + 20) != 0)
      fail("zip64 end record", "multi-disk archives are not supported");
    count = le64(z.data() + 32);
    cd_size = le64(z.data() + 40);
    cd_offset = le64(z.data() + 48);
    records_start = z64_offset;
  }
  if (cd_offset > records_start || cd_size > records_start - cd_offset)
    fail("zip central directory", "offset " + std::to_string(cd_offset) + " + size " + std::to_string(cd_size) +
                                      " runs past the end records at " + std::to_string(records_start));
  if (count > cd_size / kCentralSize)
    fail("zip central directory",
         std::to_string(count) + " entries cannot fit in " + std::to_string(cd_size) + " bytes");
  data_end = cd_offset;
  parse_central_entries(read_range(cd_offset, cd_size, "zip central directory"), count);
}

void NpzReader::Impl::parse_central_entries(const std::vector<uint8_t>& cd, uint64_t count) {
  size_t pos = 0;
  for (uint64_t k = 0; k < count; ++k) {
    const std::string where = "zip central directory entry " + std::to_string(k);
    if (cd.size() - pos < kCentralSize) fail(where, "truncated");
    const uint8_t* c = &cd[pos];
    if (le32(c) != kCentralSig) fail(where, "bad signature");
    Entry en;
    en.flags = le16(c + 8);
    en.method = le16(c + 10);
    en.crc = le32(c + 16);
    en.compressed_size = le32(c + 20);
    en.uncompressed_size = le32(c + 24);
    const size_t name_len = le16(c + 28), extra_len = le16(c + 30), comment_len = le16(c + 32);
    const uint16_t disk = le16(c + 34);
    en.local_offset = le32(c + 42);
    if (cd.size() - pos - kCentralSize < name_len + extra_len + comment_len)
      fail(where, "name/extra/comment run past the directory");
    en.member.assign(reinterpret_cast<const char*>(c + kCentralSize), name_len);
    if (en.member.empty()) fail(where, "empty member name");
    if (en.member.find('\0') != std::string::npos) fail(where, "NUL byte in the member name");
    // ZIP64 extended information: the 64-bit values of the fields that hold 0xFFFFFFFF, in order.
    const uint8_t* x = c + kCentralSize + name_len;
    const uint8_t* x_end = x + extra_len;
    const bool need_u = en.uncompressed_size == 0xFFFFFFFFu, need_c = en.compressed_size == 0xFFFFFFFFu,
               need_o = en.local_offset == 0xFFFFFFFFu;
    bool found_zip64 = false;
    while (x_end - x >= 4) {
      const uint16_t id = le16(x), len = le16(x + 2);
      if (size_t(x_end - x - 4) < len) fail(where + " '" + en.member + "'", "extra field runs past its entry");
      if (id == 0x0001) {
        found_zip64 = true;
        const uint8_t* v = x + 4;
        size_t left = len;
        auto take = [&](uint64_t& field, const char* what) {
          if (left < 8) fail(where + " '" + en.member + "'", std::string("zip64 extra field lacks the ") + what);
          field = le64(v);
          v += 8;
          left -= 8;
        };
        if (need_u) take(en.uncompressed_size, "uncompressed size");
        if (need_c) take(en.compressed_size, "compressed size");
        if (need_o) take(en.local_offset, "local header offset");
      }
      x += 4 + len;
    }
    if ((need_u || need_c || need_o) && !found_zip64)
      fail(where + " '" + en.member + "'", "32-bit size/offset is 0xFFFFFFFF but there is no zip64 extra field");
    if (disk != 0 && disk != 0xFFFF) fail(where + " '" + en.member + "'", "multi-disk archives are not supported");
    const std::string key = key_of(en.member);
    if (entries.count(key)) fail(where, "duplicate key '" + key + "'");
    order.push_back(key);
    entries.emplace(key, std::move(en));
    pos += kCentralSize + name_len + extra_len + comment_len;
  }
}

NpyArray NpzReader::Impl::read(const std::string& key) const {
  const auto it = entries.find(key);
  if (it == entries.end()) fail(key, "missing key (the archive has " + std::to_string(entries.size()) + " entries)");
  const Entry& en = it->second;
  const std::string label = name + ":" + en.member;
  auto bad = [&](const std::string& field, const std::string& problem) -> FormatError {
    return FormatError(label, field, problem);
  };
  if (en.flags & 0x0001) throw bad("zip entry", "encrypted members are not supported");
  if (en.method != 0 && en.method != 8)
    throw bad("zip entry",
              "compression method " + std::to_string(en.method) + " is not supported (expected 0 stored or 8 deflate)");
  const uint64_t max_member = limits.max_array_bytes + limits.max_header_bytes + 12;
  if (en.uncompressed_size > max_member)
    throw bad("zip entry", "uncompressed size " + std::to_string(en.uncompressed_size) + " exceeds the limit of " +
                               std::to_string(max_member));
  if (en.method == 0 && en.compressed_size != en.uncompressed_size)
    throw bad("zip entry", "stored member's compressed size " + std::to_string(en.compressed_size) +
                               " differs from its uncompressed size " + std::to_string(en.uncompressed_size));
  if (en.method == 8 && en.uncompressed_size / kMaxDeflateRatio > en.compressed_size + 64)
    throw bad("zip entry", "uncompressed size " + std::to_string(en.uncompressed_size) + " is impossible for " +
                               std::to_string(en.compressed_size) + " deflated bytes (the entry's sizes lie)");
  if (en.local_offset > data_end || data_end - en.local_offset < kLocalSize)
    throw bad("zip local header", "offset " + std::to_string(en.local_offset) + " is outside the member area");
  const std::vector<uint8_t> local = read_range(en.local_offset, kLocalSize, label + ": zip local header");
  if (le32(local.data()) != kLocalSig) throw bad("zip local header", "bad signature");
  const uint64_t data_start = en.local_offset + kLocalSize + le16(local.data() + 26) + le16(local.data() + 28);
  if (data_start > data_end || en.compressed_size > data_end - data_start)
    throw bad("zip entry", "data at " + std::to_string(data_start) + " + " + std::to_string(en.compressed_size) +
                               " bytes runs past the member area (" + std::to_string(data_end) +
                               " bytes; the entry's sizes lie)");
  std::vector<uint8_t> raw = read_range(data_start, en.compressed_size, label + ": zip entry");
  std::vector<uint8_t> plain;  // plain: (uncompressed_size,) the .npy bytes
  if (en.method == 0) {
    plain = std::move(raw);
  } else {
    plain.resize(size_t(en.uncompressed_size));
    z_stream zs{};
    if (inflateInit2(&zs, -MAX_WBITS) != Z_OK) throw bad("deflate", "zlib inflateInit2 failed");
    // zlib counts in uInt: feed input and output in chunks of at most 1 GiB.
    constexpr uint64_t kChunk = uint64_t(1) << 30;
    uint64_t in_pos = 0, out_pos = 0;
    int rc = Z_OK;
    while (rc == Z_OK) {
      if (zs.avail_in == 0 && in_pos < raw.size()) {
        zs.next_in = raw.data() + in_pos;
        zs.avail_in = uInt(std::min<uint64_t>(kChunk, raw.size() - in_pos));
        in_pos += zs.avail_in;
      }
      if (zs.avail_out == 0 && out_pos < plain.size()) {
        zs.next_out = plain.data() + out_pos;
        zs.avail_out = uInt(std::min<uint64_t>(kChunk, plain.size() - out_pos));
        out_pos += zs.avail_out;
      }
      const uInt avail_in_before = zs.avail_in, avail_out_before = zs.avail_out;
      rc = inflate(&zs, Z_NO_FLUSH);
      if (rc == Z_BUF_ERROR || (rc == Z_OK && zs.avail_in == avail_in_before && zs.avail_out == avail_out_before)) {
        // No progress: either the input ended early or the output is full before the stream's end.
        const bool out_full = zs.avail_out == 0 && out_pos == plain.size();
        inflateEnd(&zs);
        if (out_full)
          throw bad("deflate", "stream holds more than the declared " + std::to_string(en.uncompressed_size) +
                                   " bytes (the entry's sizes lie)");
        throw bad("deflate", "stream ends before its end marker (truncated or corrupt)");
      }
    }
    const uint64_t produced = zs.total_out;
    const std::string zmsg = zs.msg ? zs.msg : "";
    inflateEnd(&zs);
    if (rc != Z_STREAM_END)
      throw bad("deflate", "corrupt stream: " + (zmsg.empty() ? "zlib error " + std::to_string(rc) : zmsg));
    if (produced != en.uncompressed_size)
      throw bad("deflate", "stream holds " + std::to_string(produced) + " bytes, the entry declares " +
                               std::to_string(en.uncompressed_size) + " (the entry's sizes lie)");
  }
  uLong crc = crc32(0L, Z_NULL, 0);
  for (uint64_t p = 0; p < plain.size();) {
    const uInt n = uInt(std::min<uint64_t>(uint64_t(1) << 30, plain.size() - p));
    crc = crc32(crc, plain.data() + p, n);
    p += n;
  }
  if (uint32_t(crc) != en.crc) throw bad("zip entry", "CRC-32 mismatch (corrupt member)");
  return parse_npy(plain.data(), plain.size(), label, limits);
}

NpzReader::NpzReader(const std::string& path, const ReadLimits& limits) : impl_(std::make_unique<Impl>()) {
  impl_->name = path;
  impl_->limits = limits;
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec))
    throw FormatError(path, "file", "does not exist or is not a regular file");
  impl_->file_size = std::filesystem::file_size(path, ec);
  if (ec) throw FormatError(path, "file", "cannot get its size: " + ec.message());
  impl_->parse_directory();
}

NpzReader::NpzReader(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
NpzReader::~NpzReader() = default;
NpzReader::NpzReader(NpzReader&&) noexcept = default;
NpzReader& NpzReader::operator=(NpzReader&&) noexcept = default;
const std::string& NpzReader::path() const { return impl_->name; }
std::vector<std::string> NpzReader::keys() const { return impl_->order; }
bool NpzReader::has(const std::string& key) const { return impl_->entries.count(key) != 0; }
NpyArray NpzReader::read(const std::string& key) const { return impl_->read(key); }
uint64_t NpzReader::entry_size(const std::string& key) const {
  const auto it = impl_->entries.find(key);
  if (it == impl_->entries.end()) throw FormatError(impl_->name, key, "missing key");
  return it->second.uncompressed_size;
}

NpzReader open_npz_memory(std::vector<uint8_t> bytes, const std::string& name, const ReadLimits& limits) {
  auto impl = std::make_unique<NpzReader::Impl>();
  impl->name = name;
  impl->limits = limits;
  impl->in_memory = true;
  impl->memory = std::move(bytes);
  impl->file_size = impl->memory.size();
  impl->parse_directory();
  return NpzReader(std::move(impl));
}

// ---------------------------------------------------------------- writer

namespace {

void put16(std::vector<uint8_t>& o, uint32_t v) {
  o.push_back(uint8_t(v));
  o.push_back(uint8_t(v >> 8));
}
void put32(std::vector<uint8_t>& o, uint32_t v) {
  put16(o, v & 0xFFFF);
  put16(o, v >> 16);
}
void put64(std::vector<uint8_t>& o, uint64_t v) {
  put32(o, uint32_t(v));
  put32(o, uint32_t(v >> 32));
}

std::vector<uint8_t> deflate_raw(const std::vector<uint8_t>& in, const std::string& key) {
  z_stream zs{};
  // Level 6 (zlib's default, what zipfile uses for ZIP_DEFLATED), raw stream, default memory/strategy.
  if (deflateInit2(&zs, 6, Z_DEFLATED, -MAX_WBITS, 8, Z_DEFAULT_STRATEGY) != Z_OK)
    throw FormatError("", key, "zlib deflateInit2 failed");
  std::vector<uint8_t> out;
  std::vector<uint8_t> buf(1 << 16);
  uint64_t in_pos = 0;
  int rc = Z_OK;
  while (rc != Z_STREAM_END) {
    if (zs.avail_in == 0 && in_pos < in.size()) {
      zs.next_in = const_cast<uint8_t*>(in.data()) + in_pos;
      zs.avail_in = uInt(std::min<uint64_t>(uint64_t(1) << 30, in.size() - in_pos));
      in_pos += zs.avail_in;
    }
    zs.next_out = buf.data();
    zs.avail_out = uInt(buf.size());
    rc = deflate(&zs, in_pos == in.size() && zs.avail_in == 0 ? Z_FINISH : Z_NO_FLUSH);
    if (rc == Z_STREAM_ERROR) {
      deflateEnd(&zs);
      throw FormatError("", key, "zlib deflate failed");
    }
    out.insert(out.end(), buf.data(), buf.data() + (buf.size() - zs.avail_out));
  }
  deflateEnd(&zs);
  return out;
}

}  // namespace

std::vector<uint8_t> serialize_npz(const std::map<std::string, NpyArray>& arrays, bool compress, bool force_zip64) {
  constexpr uint32_t kDosDate1980 = (0u << 9) | (1u << 5) | 1u;  // 1980-01-01: fixed, so archives are reproducible
  std::vector<uint8_t> out, central;
  uint64_t count = 0;
  for (const auto& [key, array] : arrays) {
    const std::string member = key + ".npy";
    if (key.empty() || key.find('\0') != std::string::npos || member.size() > 0xFFFF)
      throw FormatError("", "key", "invalid archive key '" + key + "'");
    std::vector<uint8_t> plain;
    try {
      plain = serialize_npy(array);
    } catch (const FormatError& e) {
      throw FormatError("", key, e.problem());
    }
    uLong crc = crc32(0L, Z_NULL, 0);
    for (uint64_t p = 0; p < plain.size();) {
      const uInt n = uInt(std::min<uint64_t>(uint64_t(1) << 30, plain.size() - p));
      crc = crc32(crc, plain.data() + p, n);
      p += n;
    }
    const std::vector<uint8_t> packed = compress ? deflate_raw(plain, key) : std::vector<uint8_t>();
    const std::vector<uint8_t>& data = compress ? packed : plain;
    const uint64_t offset = out.size();
    const bool zip64_sizes = force_zip64 || plain.size() >= 0xFFFFFFFFu || data.size() >= 0xFFFFFFFFu;
    const bool zip64_offset = force_zip64 || offset >= 0xFFFFFFFFu;
    bool utf8 = false;
    for (unsigned char ch : member) utf8 = utf8 || ch >= 0x80;
    const uint16_t flags = utf8 ? 0x0800 : 0;  // bit 11: the name is UTF-8
    const uint16_t method = compress ? 8 : 0;
    const uint16_t version = (zip64_sizes || zip64_offset) ? 45 : 20;
    // Local header (APPNOTE 4.3.7), with the 64-bit sizes in a ZIP64 extra field when needed.
    put32(out, kLocalSig);
    put16(out, version);
    put16(out, flags);
    put16(out, method);
    put16(out, 0);
    put16(out, kDosDate1980);
    put32(out, uint32_t(crc));
    put32(out, zip64_sizes ? 0xFFFFFFFFu : uint32_t(data.size()));
    put32(out, zip64_sizes ? 0xFFFFFFFFu : uint32_t(plain.size()));
    put16(out, uint32_t(member.size()));
    put16(out, zip64_sizes ? 20 : 0);
    out.insert(out.end(), member.begin(), member.end());
    if (zip64_sizes) {
      put16(out, 0x0001);
      put16(out, 16);
      put64(out, plain.size());
      put64(out, data.size());
    }
    out.insert(out.end(), data.begin(), data.end());
    // Central directory header (APPNOTE 4.3.12).
    const uint16_t extra_len = uint16_t((zip64_sizes ? 16 : 0) + (zip64_offset ? 8 : 0));
    put32(central, kCentralSig);
    put16(central, version);  // made by: MS-DOS attributes, same spec version
    put16(central, version);
    put16(central, flags);
    put16(central, method);
    put16(central, 0);
    put16(central, kDosDate1980);
    put32(central, uint32_t(crc));
    put32(central, zip64_sizes ? 0xFFFFFFFFu : uint32_t(data.size()));
    put32(central, zip64_sizes ? 0xFFFFFFFFu : uint32_t(plain.size()));
    put16(central, uint32_t(member.size()));
    put16(central, extra_len ? extra_len + 4u : 0u);
    put16(central, 0);  // comment
    put16(central, 0);  // disk
    put16(central, 0);  // internal attributes
    put32(central, 0);  // external attributes
    put32(central, zip64_offset ? 0xFFFFFFFFu : uint32_t(offset));
    central.insert(central.end(), member.begin(), member.end());
    if (extra_len) {
      put16(central, 0x0001);
      put16(central, extra_len);
      if (zip64_sizes) {
        put64(central, plain.size());
        put64(central, data.size());
      }
      if (zip64_offset) put64(central, offset);
    }
    ++count;
  }
  const uint64_t cd_offset = out.size(), cd_size = central.size();
  out.insert(out.end(), central.begin(), central.end());
  const bool zip64_end = force_zip64 || count >= 0xFFFF || cd_offset >= 0xFFFFFFFFu || cd_size >= 0xFFFFFFFFu;
  if (zip64_end) {
    const uint64_t z64_offset = out.size();
    put32(out, kZip64EndSig);  // APPNOTE 4.3.14
    put64(out, kZip64EndSize - 12);
    put16(out, 45);
    put16(out, 45);
    put32(out, 0);
    put32(out, 0);
    put64(out, count);
    put64(out, count);
    put64(out, cd_size);
    put64(out, cd_offset);
    put32(out, kZip64LocatorSig);  // APPNOTE 4.3.15
    put32(out, 0);
    put64(out, z64_offset);
    put32(out, 1);
  }
  put32(out, kEndSig);  // APPNOTE 4.3.16
  put16(out, 0);
  put16(out, 0);
  put16(out, zip64_end ? 0xFFFF : uint32_t(count));
  put16(out, zip64_end ? 0xFFFF : uint32_t(count));
  put32(out, zip64_end ? 0xFFFFFFFFu : uint32_t(cd_size));
  put32(out, zip64_end ? 0xFFFFFFFFu : uint32_t(cd_offset));
  put16(out, 0);
  return out;
}

void write_npz(const std::string& path, const std::map<std::string, NpyArray>& arrays, bool compress) {
  std::vector<uint8_t> bytes;
  try {
    bytes = serialize_npz(arrays, compress);
  } catch (const FormatError& e) {
    throw FormatError(path, e.field(), e.problem());
  }
  write_file_atomic(path, bytes);
}

}  // namespace stacom::wf
