// engine/errors.h — the kinds of error the engine reports, so that a front end (the `stacom` CLI) can tell a
// user's bad input from an output it could not write and from a bug (tools/cli/exit_codes.h: 3, 4, 5).
//
//   wf::FormatError (weights_format/npy.h)  an input file is missing, malformed or inconsistent   → input
//   InputError                              an input that is not a file format problem (a shape that does not
//                                           fit another input, a flag value the inputs cannot satisfy) → input
//   OutputError                             an output folder or file could not be created or written → output
//   InternalError, anything else            a bug                                                → internal
// Every message is one line naming the file or option, the field and what was expected.
#pragma once

#include <stdexcept>
#include <string>

namespace stacom {

class InputError : public std::runtime_error {
 public:
  explicit InputError(const std::string& message) : std::runtime_error(message) {}
};

class OutputError : public std::runtime_error {
 public:
  explicit OutputError(const std::string& message) : std::runtime_error(message) {}
};

// A broken invariant (a bug): what a front end reports as "internal error, please report".
class InternalError : public std::runtime_error {
 public:
  explicit InternalError(const std::string& message) : std::runtime_error(message) {}
};

}  // namespace stacom
