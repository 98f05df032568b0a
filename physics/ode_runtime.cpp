// physics/ode_runtime.cpp — one-time ODE set-up and configuration checks (docs/ARCHITECTURE.md §7).
#include "physics/ode_runtime.h"

#include <ode/ode.h>

#include <mutex>

namespace stacom::physics {

bool ensure_ode_initialised() {
  static std::once_flag once;
  static bool ok = false;
  std::call_once(once, [] { ok = dInitODE2(0) != 0; });
  return ok;
}

std::string ode_configuration() {
  const char* c = dGetConfiguration();
  return c ? std::string(c) : std::string();
}

bool ode_configuration_supported(std::string* why) {
  const auto has = [](const char* token) { return dCheckConfiguration(token) != 0; };
  std::string missing;
  if (!has("ODE_double_precision")) missing += " ODE_double_precision";
  if (!has("ODE_EXT_trimesh")) missing += " ODE_EXT_trimesh";
  if (why) *why = missing.empty() ? std::string() : "ODE lacks:" + missing;
  return missing.empty();
}

}  // namespace stacom::physics
