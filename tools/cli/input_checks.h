// tools/cli/input_checks.h — the checks a command runs before its slow part: given input files exist and have a
// known extension, and the output folder can be created and written.
#pragma once

#include <initializer_list>
#include <string>

namespace stacom::cli {

// The path's extension, lower case, with its dot (".npz"); empty when it has none.
std::string lower_extension(const std::string& path);

// A given input file (an empty path is not given) must exist and have one of the extensions; a folder is allowed
// where `folder_ok`. Throws wf::FormatError naming the flag.
void check_input(const std::string& path, const char* flag, std::initializer_list<const char*> extensions,
                 bool folder_ok = false);

// Creates the output folder and proves it writable. Throws OutputError.
void check_output_dir(const std::string& dir);

// "i/n" (0 <= i < n): take every n-th item from the i-th. Throws InputError naming the flag.
struct Shard {
  long long index = 0, count = 1;
  bool takes(long long item) const { return item % count == index; }
};
Shard parse_shard(const std::string& text, const char* flag = "--shard");

}  // namespace stacom::cli
