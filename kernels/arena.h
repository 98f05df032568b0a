// kernels/arena.h — a bump allocator for per-step scratch tensors.
//
// A sampling loop runs the same ops every step; allocating fresh heap buffers each time costs
// first-touch page faults (docs/ARCHITECTURE.md §10). An Arena hands out
// 64-byte aligned slices of large blocks and reset() makes all of them free again without returning
// memory to the system. After the first step the arena has grown to the step's high-water mark and
// later steps allocate nothing. Tensors from an Arena do not own their memory: they are valid until
// the next reset() or the arena's destruction.
#pragma once

#include <cstddef>
#include <memory>
#include <vector>

#include "kernels/tensor.h"

namespace stacom {

class Arena {
 public:
  explicit Arena(size_t initial_bytes = 0);
  Arena(const Arena&) = delete;
  Arena& operator=(const Arena&) = delete;
  Arena(Arena&&) noexcept;
  Arena& operator=(Arena&&) noexcept;
  ~Arena();

  // Uninitialised storage for shape (contents unspecified).
  Tensor alloc(const Shape& shape);
  // Zero-filled storage for shape.
  Tensor zeros(const Shape& shape);
  // Raw aligned bytes (for integer scratch and the like).
  void* alloc_bytes(size_t bytes);

  // Frees every allocation at once. If more than one block was needed, they are merged into one
  // block of the high-water size so the next round fits without growing.
  void reset();

  size_t bytes_in_use() const { return in_use_; }
  size_t high_water_bytes() const { return high_water_; }
  size_t capacity_bytes() const;
  size_t block_count() const { return blocks_.size(); }

 private:
  struct Block {
    char* data = nullptr;
    size_t size = 0;
    size_t used = 0;
  };
  std::vector<Block> blocks_;
  size_t in_use_ = 0;
  size_t high_water_ = 0;
  void add_block(size_t min_bytes);
  void release_all();
};

}  // namespace stacom
