// engine/version.h — version of the stacom library (written into every output's metadata).
#pragma once

namespace stacom {
const char* version();
}  // namespace stacom
