// engine/output/atomic_file.cpp — see atomic_file.h.
#include "engine/output/atomic_file.h"

#include <unistd.h>
#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <stdexcept>

namespace stacom::output {

void write_file_atomically(const std::string& path, const std::vector<uint8_t>& bytes) {
  // The pid and a per-call number keep two processes, or two threads of one (stacom synth writes an object's
  // mesh from whichever thread needs it first), from sharing one temporary file.
  static std::atomic<uint64_t> calls{0};
  const std::string tmp = path + ".tmp." + std::to_string(::getpid()) + "." + std::to_string(calls.fetch_add(1));
  std::FILE* f = std::fopen(tmp.c_str(), "wb");
  if (!f) throw std::runtime_error(path + ": cannot create the temporary file: " + std::strerror(errno));
  const size_t written = bytes.empty() ? 0 : std::fwrite(bytes.data(), 1, bytes.size(), f);
  const int write_errno = errno;
  // fclose flushes; a full disk may only show up here.
  const bool closed = std::fclose(f) == 0;
  if (written != bytes.size() || !closed) {
    std::remove(tmp.c_str());
    throw std::runtime_error(path + ": cannot write " + std::to_string(bytes.size()) +
                             " bytes: " + std::strerror(written != bytes.size() ? write_errno : errno));
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    const int rename_errno = errno;
    std::remove(tmp.c_str());
    throw std::runtime_error(path + ": cannot rename the temporary file into place: " + std::strerror(rename_errno));
  }
}

}  // namespace stacom::output
