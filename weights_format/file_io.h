// weights_format/file_io.h — whole-file reading and atomic whole-file writing, shared by the .npy,
// .npz and manifest writers (and usable by any other writer of the project).
//
// write_file_atomic writes "<path>.tmp.<pid>", flushes and closes it, then renames it over `path`,
// so a reader never sees a partial file and a failed write leaves no output behind.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace stacom::wf {

// Reads a regular file completely. Throws FormatError(path, "file", ...) when it cannot be opened,
// is not a regular file, or is larger than max_bytes.
std::vector<uint8_t> read_file(const std::string& path, uint64_t max_bytes);

// Throws FormatError(path, "write", ...) (with errno's text) on any failure; removes the temporary.
void write_file_atomic(const std::string& path, const uint8_t* data, size_t size);
inline void write_file_atomic(const std::string& path, const std::vector<uint8_t>& bytes) {
  write_file_atomic(path, bytes.data(), bytes.size());
}

}  // namespace stacom::wf
