// tools/cli/input_checks.cpp — see input_checks.h.
#include "tools/cli/input_checks.h"

#include <unistd.h>

#include <cctype>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include "engine/errors.h"
#include "weights_format/npy.h"

namespace stacom::cli {

namespace fs = std::filesystem;

std::string lower_extension(const std::string& path) {
  std::string e = fs::path(path).extension().string();
  for (char& c : e) c = char(std::tolower(static_cast<unsigned char>(c)));
  return e;
}

void check_input(const std::string& path, const char* flag, std::initializer_list<const char*> extensions,
                 bool folder_ok) {
  if (path.empty()) return;
  std::error_code ec;
  if (!fs::exists(path, ec)) throw wf::FormatError(path, flag, "does not exist");
  if (folder_ok && fs::is_directory(path, ec)) return;
  const std::string ext = lower_extension(path);
  std::string expected;
  for (const char* e : extensions) {
    if (ext == e) return;
    expected += std::string(expected.empty() ? "" : ", ") + e;
  }
  throw wf::FormatError(
      path, flag,
      "unsupported extension \"" + ext + "\" (expected " + expected + (folder_ok ? ", or a weights folder" : "") + ")");
}

void check_output_dir(const std::string& dir) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec || !fs::is_directory(dir))
    throw OutputError(dir + ": cannot create the output folder" + (ec ? ": " + ec.message() : std::string()));
  const fs::path probe = fs::path(dir) / (".stacom-probe-" + std::to_string(::getpid()));
  {
    std::ofstream f(probe);
    if (!f) throw OutputError(dir + ": the output folder is not writable");
  }
  fs::remove(probe, ec);
}

Shard parse_shard(const std::string& text, const char* flag) {
  Shard s{-1, -1};
  char tail = 0;
  if (std::sscanf(text.c_str(), "%lld/%lld%c", &s.index, &s.count, &tail) != 2 || s.count < 1 || s.index < 0 ||
      s.index >= s.count)
    throw InputError(std::string(flag) + ": expected i/n with 0 <= i < n, got \"" + text + "\"");
  return s;
}

}  // namespace stacom::cli
