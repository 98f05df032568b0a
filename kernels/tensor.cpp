// kernels/tensor.cpp — Shape and Tensor: storage, views and copies.
#include "kernels/tensor.h"

#include <cstdlib>
#include <cstring>
#include <limits>
#include <new>
#include <stdexcept>

namespace stacom {

Shape::Shape(std::initializer_list<int64_t> dims) {
  if (dims.size() > static_cast<size_t>(kMaxDims))
    throw std::invalid_argument("Shape: at most 4 dimensions, got " + std::to_string(dims.size()));
  for (int64_t v : dims) {
    if (v < 0 && v != -1) throw std::invalid_argument("Shape: negative extent " + std::to_string(v));
    d[nd++] = v;
  }
}

int64_t Shape::numel() const {
  int64_t n = 1;
  for (int i = 0; i < nd; ++i) n *= d[i];
  return n;
}

bool Shape::operator==(const Shape& o) const {
  if (nd != o.nd) return false;
  for (int i = 0; i < nd; ++i)
    if (d[i] != o.d[i]) return false;
  return true;
}

std::string Shape::str() const {
  std::string s = "(";
  for (int i = 0; i < nd; ++i) {
    if (i) s += ", ";
    s += std::to_string(d[i]);
  }
  if (nd == 1) s += ",";
  return s + ")";
}

namespace {
struct AlignedFree {
  void operator()(void* p) const { std::free(p); }
};
}  // namespace

Tensor::Tensor(const Shape& shape) : shape_(shape) {
  for (int i = 0; i < shape.nd; ++i)
    if (shape.d[i] < 0) throw std::invalid_argument("Tensor: negative extent in " + shape.str());
  const int64_t n = shape.numel();
  if (n > std::numeric_limits<int64_t>::max() / 8) throw std::length_error("Tensor: shape too large " + shape.str());
  const size_t bytes = ((static_cast<size_t>(n) * sizeof(float) + 63) / 64) * 64;
  void* p = std::aligned_alloc(64, bytes == 0 ? 64 : bytes);
  if (!p) throw std::bad_alloc();
  std::memset(p, 0, bytes == 0 ? 64 : bytes);
  owner_ = std::shared_ptr<void>(p, AlignedFree{});
  data_ = static_cast<float*>(p);
  set_contiguous_strides();
}

Tensor Tensor::wrap(float* data, const Shape& shape) {
  Tensor t;
  t.data_ = data;
  t.shape_ = shape;
  t.set_contiguous_strides();
  return t;
}

Tensor Tensor::full(const Shape& shape, float value) {
  Tensor t(shape);
  t.fill(value);
  return t;
}

void Tensor::set_contiguous_strides() {
  int64_t s = 1;
  for (int i = shape_.nd - 1; i >= 0; --i) {
    strides_[i] = s;
    s *= shape_.d[i];
  }
}

bool Tensor::is_contiguous() const {
  int64_t s = 1;
  for (int i = shape_.nd - 1; i >= 0; --i) {
    if (shape_.d[i] != 1 && strides_[i] != s) return false;
    s *= shape_.d[i];
  }
  return true;
}

Tensor Tensor::reshape(const Shape& shape) const {
  if (!is_contiguous()) throw std::invalid_argument("Tensor::reshape: tensor is not contiguous");
  Shape s = shape;
  int infer = -1;
  int64_t known = 1;
  for (int i = 0; i < s.nd; ++i) {
    if (s.d[i] == -1) {
      if (infer >= 0) throw std::invalid_argument("Tensor::reshape: more than one -1 in " + shape.str());
      infer = i;
    } else {
      known *= s.d[i];
    }
  }
  if (infer >= 0) {
    if (known == 0 || numel() % known != 0)
      throw std::invalid_argument("Tensor::reshape: cannot infer " + shape.str() + " from " + shape_.str());
    s.d[infer] = numel() / known;
  }
  if (s.numel() != numel())
    throw std::invalid_argument("Tensor::reshape: " + shape_.str() + " to " + s.str() + " changes the element count");
  Tensor t = *this;
  t.shape_ = s;
  t.set_contiguous_strides();
  return t;
}

Tensor Tensor::slice(int dim, int64_t begin, int64_t end) const {
  if (dim < 0) dim += shape_.nd;
  if (dim < 0 || dim >= shape_.nd) throw std::out_of_range("Tensor::slice: bad dim");
  if (begin < 0 || end < begin || end > shape_.d[dim])
    throw std::out_of_range("Tensor::slice: [" + std::to_string(begin) + ", " + std::to_string(end) +
                            ") out of extent " + std::to_string(shape_.d[dim]));
  Tensor t = *this;
  t.data_ = data_ + begin * strides_[dim];
  t.shape_.d[dim] = end - begin;
  return t;
}

Tensor Tensor::select(int dim, int64_t index) const {
  if (dim < 0) dim += shape_.nd;
  if (dim < 0 || dim >= shape_.nd) throw std::out_of_range("Tensor::select: bad dim");
  if (index < 0 || index >= shape_.d[dim]) throw std::out_of_range("Tensor::select: index out of range");
  Tensor t = *this;
  t.data_ = data_ + index * strides_[dim];
  for (int i = dim; i + 1 < shape_.nd; ++i) {
    t.shape_.d[i] = shape_.d[i + 1];
    t.strides_[i] = strides_[i + 1];
  }
  t.shape_.nd = shape_.nd - 1;
  return t;
}

Tensor Tensor::transpose(int a, int b) const {
  if (a < 0) a += shape_.nd;
  if (b < 0) b += shape_.nd;
  if (a < 0 || b < 0 || a >= shape_.nd || b >= shape_.nd) throw std::out_of_range("Tensor::transpose: bad dims");
  Tensor t = *this;
  std::swap(t.shape_.d[a], t.shape_.d[b]);
  std::swap(t.strides_[a], t.strides_[b]);
  return t;
}

Tensor Tensor::permute(std::initializer_list<int> order) const {
  if (static_cast<int>(order.size()) != shape_.nd) throw std::invalid_argument("Tensor::permute: wrong rank");
  Tensor t = *this;
  int i = 0;
  unsigned seen = 0;
  for (int src : order) {
    if (src < 0 || src >= shape_.nd || (seen >> src) & 1u) throw std::invalid_argument("Tensor::permute: bad order");
    seen |= 1u << src;
    t.shape_.d[i] = shape_.d[src];
    t.strides_[i] = strides_[src];
    ++i;
  }
  return t;
}

namespace {
// Calls f(offset) for every element in row-major index order.
template <class F>
void for_each_offset(const Shape& s, const std::array<int64_t, kMaxDims>& st, F&& f) {
  int64_t n = s.numel();
  if (n == 0) return;
  std::array<int64_t, kMaxDims> idx{};
  int64_t off = 0;
  for (int64_t k = 0; k < n; ++k) {
    f(k, off);
    for (int i = s.nd - 1; i >= 0; --i) {
      if (++idx[i] < s.d[i]) {
        off += st[i];
        break;
      }
      off -= st[i] * (s.d[i] - 1);
      idx[i] = 0;
    }
  }
}
}  // namespace

Tensor Tensor::clone() const {
  Tensor t(shape_);
  t.copy_from(*this);
  return t;
}

Tensor Tensor::contiguous() const { return is_contiguous() ? *this : clone(); }

void Tensor::copy_from(const Tensor& src) {
  if (src.shape_ != shape_)
    throw std::invalid_argument("Tensor::copy_from: shape " + src.shape_.str() + " into " + shape_.str());
  if (is_contiguous() && src.is_contiguous()) {
    if (numel()) std::memmove(data_, src.data_, static_cast<size_t>(numel()) * sizeof(float));
    return;
  }
  // Gather the source in index order, then scatter.
  Tensor tmp = src.is_contiguous() ? src : Tensor(shape_);
  if (!src.is_contiguous()) {
    float* out = tmp.data_;
    for_each_offset(shape_, src.strides_, [&](int64_t k, int64_t off) { out[k] = src.data_[off]; });
  }
  const float* in = tmp.data_;
  for_each_offset(shape_, strides_, [&](int64_t k, int64_t off) { data_[off] = in[k]; });
}

void Tensor::fill(float value) {
  for_each_offset(shape_, strides_, [&](int64_t, int64_t off) { data_[off] = value; });
}

}  // namespace stacom
