// tests/test_support.cpp — see test_support.h.
#include "tests/test_support.h"

#include <unistd.h>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <sstream>
#include <stdexcept>

namespace stacom::test {

std::string fixture_path(const std::string& name) { return std::string(STACOM_FIXTURES_DIR) + "/" + name; }

std::optional<std::string> shared_data(const std::string& rel) {
  const std::string p = std::string(STACOM_SHARED_DATA_DIR) + "/" + rel;
  if (!std::filesystem::exists(p)) {
    std::fprintf(stderr, "SKIP: shared data %s not found (needs ../shared/data beside the checkout)\n", p.c_str());
    return std::nullopt;
  }
  return p;
}

std::string binary_dir() { return STACOM_BINARY_DIR; }

std::string temp_dir(const std::string& tag) {
  static std::atomic<int> counter{0};
  const auto p = std::filesystem::path(STACOM_BINARY_DIR) / "test_tmp" /
                 (tag + "_" + std::to_string(::getpid()) + "_" + std::to_string(counter++));
  std::filesystem::remove_all(p);
  std::filesystem::create_directories(p);
  return p.string();
}

Tensor random_tensor(const Shape& shape, uint64_t seed, float lo, float hi) {
  Tensor t(shape);
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<float> u(lo, hi);
  for (int64_t i = 0; i < t.numel(); ++i) t.data()[i] = u(rng);
  return t;
}

std::vector<double> random_doubles(size_t n, uint64_t seed, double lo, double hi) {
  std::vector<double> v(n);
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(lo, hi);
  for (double& x : v) x = u(rng);
  return v;
}

std::string DiffReport::str() const {
  std::ostringstream s;
  s << "max|diff|=" << max_abs_diff << " max|ref|=" << max_abs_ref << " rel=" << relative() << " at " << worst_index;
  return s.str();
}

template <class T>
static DiffReport compare_impl(const T* a, const T* ref, int64_t n) {
  DiffReport r;
  for (int64_t i = 0; i < n; ++i) {
    const double d = std::fabs(double(a[i]) - double(ref[i]));
    if (!(d <= r.max_abs_diff)) {  // also catches NaN
      r.max_abs_diff = std::isnan(d) ? INFINITY : d;
      r.worst_index = i;
    }
    r.max_abs_ref = std::max(r.max_abs_ref, std::fabs(double(ref[i])));
  }
  return r;
}

DiffReport compare(const float* a, const float* ref, int64_t n) { return compare_impl(a, ref, n); }
DiffReport compare(const double* a, const double* ref, int64_t n) { return compare_impl(a, ref, n); }

DiffReport compare(const Tensor& a, const Tensor& ref) {
  if (a.shape() != ref.shape())
    throw std::invalid_argument("compare: shape " + a.shape().str() + " vs " + ref.shape().str());
  const Tensor ac = a.contiguous(), rc = ref.contiguous();
  return compare_impl(ac.data(), rc.data(), ac.numel());
}

}  // namespace stacom::test
