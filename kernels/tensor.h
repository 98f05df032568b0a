// kernels/tensor.h — the engine's array type: up to 4-D, float32, row-major, with strided views.
//
// A Tensor is a (pointer, shape, strides) triple plus an optional owner that keeps heap storage
// alive. Tensors made by Tensor(shape) own zero-initialised storage; Tensor::wrap() views memory
// owned elsewhere (an Arena, a weights file, a caller's buffer). Views (reshape of a contiguous
// tensor, slice, transpose, select) share storage and never copy.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <initializer_list>
#include <memory>
#include <string>

namespace stacom {

constexpr int kMaxDims = 4;

// Shape: up to kMaxDims extents. A 0-D shape (nd == 0) is a scalar with one element.
struct Shape {
  int nd = 0;
  std::array<int64_t, kMaxDims> d{};

  Shape() = default;
  Shape(std::initializer_list<int64_t> dims);  // throws std::invalid_argument beyond 4-D or if < 0
  int64_t operator[](int i) const { return d[i]; }
  int64_t& operator[](int i) { return d[i]; }
  int64_t numel() const;
  bool operator==(const Shape& o) const;
  bool operator!=(const Shape& o) const { return !(*this == o); }
  std::string str() const;  // "(2, 3, 4)"
};

class Tensor {
 public:
  Tensor() = default;
  // Owned, 64-byte aligned, zero-initialised storage.
  explicit Tensor(const Shape& shape);
  // Non-owning view of contiguous memory; the caller keeps it alive.
  static Tensor wrap(float* data, const Shape& shape);
  static Tensor wrap(const float* data, const Shape& shape) { return wrap(const_cast<float*>(data), shape); }
  static Tensor zeros(const Shape& shape) { return Tensor(shape); }
  static Tensor full(const Shape& shape, float value);

  bool empty() const { return data_ == nullptr; }
  float* data() { return data_; }
  const float* data() const { return data_; }
  const Shape& shape() const { return shape_; }
  int ndim() const { return shape_.nd; }
  int64_t dim(int i) const { return shape_.d[i < 0 ? i + shape_.nd : i]; }
  int64_t stride(int i) const { return strides_[i < 0 ? i + shape_.nd : i]; }
  int64_t numel() const { return shape_.numel(); }
  bool is_contiguous() const;

  // Element access by index (any strides).
  float& at(int64_t i0) { return data_[i0 * strides_[0]]; }
  float& at(int64_t i0, int64_t i1) { return data_[i0 * strides_[0] + i1 * strides_[1]]; }
  float& at(int64_t i0, int64_t i1, int64_t i2) {
    return data_[i0 * strides_[0] + i1 * strides_[1] + i2 * strides_[2]];
  }
  float& at(int64_t i0, int64_t i1, int64_t i2, int64_t i3) {
    return data_[i0 * strides_[0] + i1 * strides_[1] + i2 * strides_[2] + i3 * strides_[3]];
  }
  float at(int64_t i0) const { return const_cast<Tensor*>(this)->at(i0); }
  float at(int64_t i0, int64_t i1) const { return const_cast<Tensor*>(this)->at(i0, i1); }
  float at(int64_t i0, int64_t i1, int64_t i2) const { return const_cast<Tensor*>(this)->at(i0, i1, i2); }
  float at(int64_t i0, int64_t i1, int64_t i2, int64_t i3) const {
    return const_cast<Tensor*>(this)->at(i0, i1, i2, i3);
  }

  // Views. reshape requires a contiguous tensor (one extent may be -1); the others work on any strides.
  Tensor reshape(const Shape& shape) const;
  Tensor slice(int dim, int64_t begin, int64_t end) const;  // [begin, end) along dim
  Tensor select(int dim, int64_t index) const;              // drops dim
  Tensor transpose(int a, int b) const;
  Tensor permute(std::initializer_list<int> order) const;

  // Copies.
  Tensor clone() const;               // contiguous owned copy
  Tensor contiguous() const;          // *this if already contiguous, else clone()
  void copy_from(const Tensor& src);  // same shape, any strides on both sides
  void fill(float value);

 private:
  float* data_ = nullptr;
  Shape shape_;
  std::array<int64_t, kMaxDims> strides_{};
  std::shared_ptr<void> owner_;
  void set_contiguous_strides();
};

}  // namespace stacom
