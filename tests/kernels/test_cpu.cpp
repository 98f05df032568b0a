// tests/kernels/test_cpu.cpp — CPU feature detection and the STACOM_ISA override (kernels/cpu.h).
#include <doctest/doctest.h>

#include <fstream>
#include <set>
#include <sstream>
#include <string>

#include "kernels/cpu.h"

using namespace stacom;

namespace {

// The "flags" line of /proc/cpuinfo (Linux's own view of cpuid and the OS state), or empty.
std::set<std::string> linux_cpu_flags() {
  std::ifstream in("/proc/cpuinfo");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("flags", 0) != 0) continue;
    std::istringstream words(line.substr(line.find(':') + 1));
    std::set<std::string> flags;
    for (std::string w; words >> w;) flags.insert(w);
    return flags;
  }
  return {};
}

CpuFeatures all_features() {
  CpuFeatures f;
  f.fma = f.f16c = f.avx = f.avx2 = true;
  f.avx512f = f.avx512bw = f.avx512dq = f.avx512vl = true;
  f.os_saves_ymm = f.os_saves_zmm = true;
  return f;
}

}  // namespace

TEST_CASE("cpu: detection agrees with the kernel's /proc/cpuinfo flags") {
  const std::set<std::string> flags = linux_cpu_flags();
  if (flags.empty()) {
    MESSAGE("SKIP: no /proc/cpuinfo flags line");
    return;
  }
  const CpuFeatures& f = cpu_features();
  MESSAGE("cpu: " << f.vendor << " / " << f.brand << ", best isa " << std::string(isa_name(best_supported_isa(f))));
  CHECK(!f.vendor.empty());
  // Linux hides a flag when the OS does not enable its register state, so the detected "usable"
  // ISA must match the flags exactly.
  CHECK(f.fma == flags.count("fma"));
  CHECK(f.avx2 == flags.count("avx2"));
  CHECK(f.f16c == flags.count("f16c"));
  CHECK(f.avx512f == flags.count("avx512f"));
  CHECK(f.avx512bw == flags.count("avx512bw"));
  CHECK(f.avx512dq == flags.count("avx512dq"));
  CHECK(f.avx512vl == flags.count("avx512vl"));
  const bool linux_avx512 = flags.count("avx512f") && flags.count("avx512bw") && flags.count("avx512dq") &&
                            flags.count("avx512vl") && flags.count("avx2") && flags.count("fma");
  CHECK(isa_supported(Isa::Avx512) == linux_avx512);
  CHECK(isa_supported(Isa::Avx2) == (flags.count("avx2") && flags.count("fma") && flags.count("f16c")));
  CHECK(isa_supported(Isa::Generic));
}

TEST_CASE("cpu: ISA names round-trip, unknown names are rejected") {
  for (Isa isa : {Isa::Generic, Isa::Avx2, Isa::Avx512}) CHECK(parse_isa(isa_name(isa)) == isa);
  CHECK(!parse_isa("AVX512").has_value());
  CHECK(!parse_isa("sse4").has_value());
  CHECK(!parse_isa("").has_value());
}

TEST_CASE("cpu: which ISA a feature set supports") {
  CpuFeatures f = all_features();
  CHECK(best_supported_isa(f) == Isa::Avx512);
  f.os_saves_zmm = false;  // an OS that does not save ZMM state: AVX-512 unusable
  CHECK(best_supported_isa(f) == Isa::Avx2);
  f = all_features();
  f.avx512vl = false;
  CHECK(best_supported_isa(f) == Isa::Avx2);
  f.fma = false;  // AVX2 without FMA is not our AVX2 path
  CHECK(best_supported_isa(f) == Isa::Generic);
  f = all_features();
  f.os_saves_ymm = false;
  CHECK(best_supported_isa(f) == Isa::Generic);
  CHECK(best_supported_isa(CpuFeatures{}) == Isa::Generic);
}

TEST_CASE("cpu: STACOM_ISA resolution") {
  const CpuFeatures full = all_features();
  CpuFeatures avx2_only = full;
  avx2_only.avx512f = false;
  std::string warning;

  CHECK(resolve_isa(nullptr, full, &warning) == Isa::Avx512);
  CHECK(warning.empty());
  CHECK(resolve_isa("", full, &warning) == Isa::Avx512);
  CHECK(resolve_isa("generic", full, &warning) == Isa::Generic);
  CHECK(resolve_isa("avx2", full, &warning) == Isa::Avx2);
  CHECK(warning.empty());

  CHECK(resolve_isa("avx512", avx2_only, &warning) == Isa::Avx2);  // never an illegal instruction
  CHECK(warning.find("not supported") != std::string::npos);
  warning.clear();
  CHECK(resolve_isa("neon", full, &warning) == Isa::Avx512);
  CHECK(warning.find("generic|avx2|avx512") != std::string::npos);
  CHECK(resolve_isa("neon", full, nullptr) == Isa::Avx512);  // no warning sink: still safe
}

TEST_CASE("cpu: the active ISA is supported here") {
  CHECK(isa_supported(active_isa()));
  CHECK(active_isa() == active_isa());  // read once, stable
}
