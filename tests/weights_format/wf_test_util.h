// tests/weights_format/wf_test_util.h — helpers for the weights_format tests: the value formulas of
// tools/reference/fixtures_weights_format.py, byte-buffer edits, and "this throws a FormatError
// naming that field" checks.
#pragma once

#include <doctest/doctest.h>

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "weights_format/npy.h"

namespace stacom::wf::testutil {

// The fixture formula of flat index i for `dtype` (see fixtures_weights_format.py), as double.
inline double fixture_value(DType dtype, int64_t i) {
  switch (dtype) {
    case DType::f32:
    case DType::f64:
    case DType::f16:
    case DType::bf16:
      return double(i % 17) * 0.5 - 4.0;
    case DType::i32:
    case DType::i64:
      return double(i * 7 - 20);
    case DType::u8:
      return double((i * 7) % 256);
    case DType::u16:
      return double((i * 1000) % 65536);
    case DType::b1:
      return i % 3 == 0 ? 1.0 : 0.0;
    case DType::u32:
      return double((i * 100003) % 4294967296LL);  // no NumPy fixture yet
  }
  return 0.0;
}

// Runs `fn`, requires a FormatError, and checks that its message names `file_part` and `field`.
inline void require_format_error(const std::function<void()>& fn, const std::string& file_part,
                                 const std::string& field) {
  bool thrown = false;
  try {
    fn();
  } catch (const FormatError& e) {
    thrown = true;
    const std::string msg = e.what();
    INFO("message: " << msg);
    CHECK(msg.find(file_part) != std::string::npos);
    CHECK(e.field().find(field) != std::string::npos);
    CHECK(msg.find('\n') == std::string::npos);  // one line
  }
  CHECK_MESSAGE(thrown, "expected a FormatError naming field '" << field << "'");
}

}  // namespace stacom::wf::testutil
