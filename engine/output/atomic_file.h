// engine/output/atomic_file.h — writes an output file whole or not at all.
//
// Every output of `stacom generate` (motion.npz, scene.glb, preview.png) goes through here: the bytes
// are written to a temporary name in the same folder and renamed into place, so a reader never sees a
// partial file and a failed run leaves no file behind (docs/ARCHITECTURE.md §3, "Errors").
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace stacom::output {

// Writes `bytes` to "<path>.tmp.<pid>", flushes it and renames it to `path`. Throws std::runtime_error
// "<path>: <what failed>: <reason>" on failure, after removing the temporary file.
void write_file_atomically(const std::string& path, const std::vector<uint8_t>& bytes);

}  // namespace stacom::output
