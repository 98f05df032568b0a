// tests/fuzz/fuzz_support.h — what the fuzz entry points share: a private scratch folder for the readers
// that take a path, and the checks that turn a wrong result into a crash the fuzzer reports (a reader that
// returns an inconsistent mesh, or an error that is not one line naming the file, is as much a bug as a
// crash).
#pragma once

#include <cstddef>
#include <cstdint>
#include <exception>
#include <string>

#include "engine/geometry/mesh.h"

namespace stacom::fuzz {

// <$TMPDIR, else /dev/shm, else /tmp>/stacom-fuzz-<pid>/, created on first use and removed at exit.
const std::string& scratch_dir();
// Writes the bytes to scratch_dir()/name, replacing the file, and returns its path.
std::string write_scratch(const std::string& name, const uint8_t* data, size_t size);

// Prints "fuzz <target>: <what>" and aborts, which libFuzzer and the replay both report as a crash.
[[noreturn]] void invariant_failed(const char* target, const std::string& what);
// A reader's error: one line, naming the file it was given.
void check_error_message(const char* target, const std::exception& e, const std::string& file);
// A loaded mesh: triangles with indices in range, finite vertices, one normal per vertex or none,
// one-line warnings; also computes its area and edge report so that every face is read.
void check_mesh(const char* target, const geometry::LoadedMesh& loaded);

}  // namespace stacom::fuzz
