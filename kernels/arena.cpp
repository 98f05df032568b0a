// kernels/arena.cpp — bump allocation in chained blocks, merged on reset.
#include "kernels/arena.h"

#include <algorithm>
#include <cstdlib>
#include <cstring>
#include <new>
#include <stdexcept>
#include <utility>

namespace stacom {

namespace {
constexpr size_t kAlign = 64;
constexpr size_t kMinBlock = size_t(1) << 20;  // 1 MiB
size_t round_up(size_t n) { return (n + kAlign - 1) / kAlign * kAlign; }
}  // namespace

Arena::Arena(size_t initial_bytes) {
  if (initial_bytes) add_block(initial_bytes);
}

Arena::Arena(Arena&& o) noexcept : blocks_(std::move(o.blocks_)), in_use_(o.in_use_), high_water_(o.high_water_) {
  o.blocks_.clear();
  o.in_use_ = o.high_water_ = 0;
}

Arena& Arena::operator=(Arena&& o) noexcept {
  if (this != &o) {
    release_all();
    blocks_ = std::move(o.blocks_);
    in_use_ = o.in_use_;
    high_water_ = o.high_water_;
    o.blocks_.clear();
    o.in_use_ = o.high_water_ = 0;
  }
  return *this;
}

Arena::~Arena() { release_all(); }

void Arena::release_all() {
  for (Block& b : blocks_) std::free(b.data);
  blocks_.clear();
}

void Arena::add_block(size_t min_bytes) {
  size_t size = round_up(std::max(min_bytes, kMinBlock));
  if (!blocks_.empty()) size = std::max(size, blocks_.back().size * 2);  // geometric growth
  void* p = std::aligned_alloc(kAlign, size);
  if (!p) throw std::bad_alloc();
  blocks_.push_back(Block{static_cast<char*>(p), size, 0});
}

void* Arena::alloc_bytes(size_t bytes) {
  const size_t need = round_up(bytes == 0 ? 1 : bytes);
  if (blocks_.empty() || blocks_.back().size - blocks_.back().used < need) add_block(need);
  Block& b = blocks_.back();
  void* p = b.data + b.used;
  b.used += need;
  in_use_ += need;
  if (in_use_ > high_water_) high_water_ = in_use_;
  return p;
}

Tensor Arena::alloc(const Shape& shape) {
  const int64_t n = shape.numel();
  if (n < 0) throw std::invalid_argument("Arena::alloc: negative shape " + shape.str());
  return Tensor::wrap(static_cast<float*>(alloc_bytes(static_cast<size_t>(n) * sizeof(float))), shape);
}

Tensor Arena::zeros(const Shape& shape) {
  Tensor t = alloc(shape);
  if (t.numel()) std::memset(t.data(), 0, static_cast<size_t>(t.numel()) * sizeof(float));
  return t;
}

void Arena::reset() {
  if (blocks_.size() > 1) {
    const size_t want = round_up(high_water_);
    release_all();
    add_block(want);
  }
  for (Block& b : blocks_) b.used = 0;
  in_use_ = 0;
}

size_t Arena::capacity_bytes() const {
  size_t c = 0;
  for (const Block& b : blocks_) c += b.size;
  return c;
}

}  // namespace stacom
