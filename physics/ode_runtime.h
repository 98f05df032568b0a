// physics/ode_runtime.h — process-wide ODE initialisation and the library's build configuration.
// ODE must be initialised once per process (dInitODE2) before any world exists; every worker
// thread that steps a world then allocates its own ODE data (dAllocateODEDataForThread).
#pragma once

#include <string>

namespace stacom::physics {

// Initialises ODE once (thread-safe, idempotent). Returns false if ODE refused.
bool ensure_ode_initialised();
// dGetConfiguration(), e.g. "ODE ODE_EXT_trimesh ... ODE_double_precision".
std::string ode_configuration();
// True when the linked ODE has the features the stability stage relies on: double precision and trimesh collision.
// Without OU (its thread-local caches; Debian's build has none) the trimesh collider's caches are process-wide, so
// trimesh collisions run in one thread at a time (engine/stability/stage.cpp); the other shapes keep no such cache
// and collide in several threads at once (tests/physics/test_world.cpp).
bool ode_configuration_supported(std::string* why = nullptr);

}  // namespace stacom::physics
