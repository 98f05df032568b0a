// weights_format/file_io.cpp — whole-file reading and atomic writing (temporary name + rename).
#include "weights_format/file_io.h"

#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <system_error>

#include "weights_format/npy.h"

namespace stacom::wf {

std::vector<uint8_t> read_file(const std::string& path, uint64_t max_bytes) {
  std::error_code ec;
  const std::filesystem::file_status st = std::filesystem::status(path, ec);
  if (ec || !std::filesystem::exists(st)) throw FormatError(path, "file", "does not exist");
  if (!std::filesystem::is_regular_file(st)) throw FormatError(path, "file", "is not a regular file");
  const uint64_t size = std::filesystem::file_size(path, ec);
  if (ec) throw FormatError(path, "file", "cannot get its size: " + ec.message());
  if (size > max_bytes)
    throw FormatError(path, "file",
                      "is " + std::to_string(size) + " bytes, more than the limit of " + std::to_string(max_bytes));
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) throw FormatError(path, "file", std::string("cannot open: ") + std::strerror(errno));
  std::vector<uint8_t> bytes(size);
  const size_t got = size ? std::fread(bytes.data(), 1, size, f) : 0;
  std::fclose(f);
  if (got != size)
    throw FormatError(path, "file", "short read (" + std::to_string(got) + " of " + std::to_string(size) + " bytes)");
  return bytes;
}

void write_file_atomic(const std::string& path, const uint8_t* data, size_t size) {
  const std::string tmp = path + ".tmp." + std::to_string(static_cast<long>(::getpid()));
  std::FILE* f = std::fopen(tmp.c_str(), "wb");
  if (!f) throw FormatError(path, "write", "cannot create '" + tmp + "': " + std::strerror(errno));
  bool ok = size == 0 || std::fwrite(data, 1, size, f) == size;
  int saved_errno = errno;
  ok = (std::fflush(f) == 0) && ok;
  if (ok && ::fsync(::fileno(f)) != 0) ok = false;
  if (!ok) saved_errno = errno;
  if (std::fclose(f) != 0 && ok) {
    ok = false;
    saved_errno = errno;
  }
  if (!ok) {
    std::remove(tmp.c_str());
    throw FormatError(path, "write", std::string("writing failed: ") + std::strerror(saved_errno));
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    saved_errno = errno;
    std::remove(tmp.c_str());
    throw FormatError(path, "write",
                      std::string("cannot rename the temporary into place: ") + std::strerror(saved_errno));
  }
}

}  // namespace stacom::wf
