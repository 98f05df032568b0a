// engine/version.cpp — the library's version string, stamped by CMake.
#include "engine/version.h"

namespace stacom {
const char* version() { return STACOM_VERSION; }
}  // namespace stacom
