// kernels/tape.h — reverse-mode automatic differentiation for gradients with respect to inputs.
//
// The tape is a topologically ordered array of nodes {value, inputs, backward closure}. Guidance
// needs d(loss)/d(state) only, never weight gradients, so:
//   - leaves are marked as needing a gradient or not (weights are plain Tensors, not leaves at all);
//   - needs_grad propagates forward: a node needs a gradient iff one of its inputs does;
//   - a node that needs no gradient stores no backward closure and costs nothing in backward().
//
// Ops are free functions in kernels/autodiff/ (one header per op family) with the signature
//   Var op(Tape& tape, Var x, ..., const Tensor& weight, ...)
// They compute the forward with the kernels of kernels/ops/, allocate outputs and saved buffers
// from tape.arena(), and record a closure that calls the op's backward kernel. Inside a closure,
// tape.grad_for(input) returns the input's zero-initialised gradient accumulator (or nullptr when
// that input needs no gradient); closures ADD into it, since a Var may feed several ops.
//
// Shapes: a Var's gradient always has its value's shape (and is contiguous).
#pragma once

#include <cstdint>
#include <functional>
#include <initializer_list>
#include <vector>

#include "kernels/arena.h"
#include "kernels/tensor.h"

namespace stacom {

struct Var {
  int32_t id = -1;
  bool valid() const { return id >= 0; }
};

class Tape {
 public:
  // BackwardFn receives the node's output gradient dy (contiguous, the value's shape).
  using BackwardFn = std::function<void(Tape& tape, const Tensor& dy)>;

  // Scratch memory comes from `arena` (owned by the caller, reset by the caller between uses);
  // with nullptr the tape owns an arena of its own.
  explicit Tape(Arena* arena = nullptr);
  Tape(const Tape&) = delete;
  Tape& operator=(const Tape&) = delete;

  // A leaf: an input tensor. Not copied: the caller keeps it alive while the tape is used.
  Var input(const Tensor& value, bool needs_grad);
  Var constant(const Tensor& value) { return input(value, false); }

  // Records an op output. `backward` is stored only if some input needs a gradient.
  Var record(const Tensor& value, std::initializer_list<Var> inputs, BackwardFn backward);
  Var record(const Tensor& value, const std::vector<Var>& inputs, BackwardFn backward);

  const Tensor& value(Var v) const;
  bool needs_grad(Var v) const;
  bool any_needs_grad(std::initializer_list<Var> vs) const;

  // Runs the reverse pass from `output`. dy defaults to ones (a scalar loss gets d/dloss = 1).
  // Gradients accumulate: to run it again on the same recording (another seed dy: a second
  // vector-Jacobian product without recording the forward again), call zero_grads() first. That is
  // sound because no op's backward closure changes what its forward saved (the closures of
  // kernels/autodiff read their captures only; tests/models/test_velocity_tape.cpp checks a second pass
  // over the velocity network's tape, which records most of them, against a fresh recording bit for bit).
  void backward(Var output, const Tensor* dy = nullptr);
  // Sets every gradient accumulated so far to zero (keeps the buffers).
  void zero_grads();

  // After backward(): the gradient of a Var that needs one (zeros if no path reached it).
  const Tensor& grad(Var v);
  // Inside backward closures: the accumulator of `v`, nullptr if v needs no gradient.
  Tensor* grad_for(Var v);

  Arena& arena() { return *arena_; }
  size_t size() const { return nodes_.size(); }
  // Forgets every node. Does not reset the arena (the caller owns that decision).
  void clear();

 private:
  struct Node {
    Tensor value;
    Tensor grad;  // allocated lazily in backward()
    std::vector<int32_t> inputs;
    BackwardFn backward;
    bool needs_grad = false;
  };
  std::vector<Node> nodes_;
  Arena own_arena_;
  Arena* arena_;
  const Node& node(Var v) const;
};

}  // namespace stacom
