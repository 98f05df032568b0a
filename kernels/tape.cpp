// kernels/tape.cpp — the reverse-mode tape: recording, reverse sweep, gradient accumulators.
#include "kernels/tape.h"

#include <stdexcept>
#include <string>

namespace stacom {

Tape::Tape(Arena* arena) : arena_(arena ? arena : &own_arena_) {}

const Tape::Node& Tape::node(Var v) const {
  if (v.id < 0 || static_cast<size_t>(v.id) >= nodes_.size())
    throw std::out_of_range("Tape: invalid Var id " + std::to_string(v.id));
  return nodes_[static_cast<size_t>(v.id)];
}

Var Tape::input(const Tensor& value, bool needs_grad) {
  Node n;
  n.value = value;
  n.needs_grad = needs_grad;
  nodes_.push_back(std::move(n));
  return Var{static_cast<int32_t>(nodes_.size() - 1)};
}

Var Tape::record(const Tensor& value, std::initializer_list<Var> inputs, BackwardFn backward) {
  return record(value, std::vector<Var>(inputs), std::move(backward));
}

Var Tape::record(const Tensor& value, const std::vector<Var>& inputs, BackwardFn backward) {
  Node n;
  n.value = value;
  for (Var in : inputs) {
    const Node& src = node(in);
    n.inputs.push_back(in.id);
    n.needs_grad = n.needs_grad || src.needs_grad;
  }
  if (n.needs_grad) n.backward = std::move(backward);
  nodes_.push_back(std::move(n));
  return Var{static_cast<int32_t>(nodes_.size() - 1)};
}

const Tensor& Tape::value(Var v) const { return node(v).value; }
bool Tape::needs_grad(Var v) const { return node(v).needs_grad; }

bool Tape::any_needs_grad(std::initializer_list<Var> vs) const {
  for (Var v : vs)
    if (node(v).needs_grad) return true;
  return false;
}

Tensor* Tape::grad_for(Var v) {
  node(v);
  Node& n = nodes_[static_cast<size_t>(v.id)];
  if (!n.needs_grad) return nullptr;
  if (n.grad.empty()) n.grad = arena_->zeros(n.value.shape());
  return &n.grad;
}

void Tape::backward(Var output, const Tensor* dy) {
  node(output);  // validates the id
  Node& out = nodes_[static_cast<size_t>(output.id)];
  if (!out.needs_grad) return;  // nothing on the tape asks for a gradient
  Tensor* g = grad_for(output);
  if (dy) {
    if (dy->shape() != out.value.shape())
      throw std::invalid_argument("Tape::backward: dy shape " + dy->shape().str() + " vs output " +
                                  out.value.shape().str());
    g->copy_from(*dy);
  } else {
    g->fill(1.0f);
  }
  for (int32_t i = output.id; i >= 0; --i) {
    Node& n = nodes_[static_cast<size_t>(i)];
    if (!n.backward || n.grad.empty()) continue;  // leaf, no grad needed, or not reached
    // Closures only call grad_for() on earlier nodes; nodes_ is never resized during the sweep.
    n.backward(*this, n.grad);
  }
}

const Tensor& Tape::grad(Var v) {
  Tensor* g = grad_for(v);
  if (!g) throw std::invalid_argument("Tape::grad: Var " + std::to_string(v.id) + " does not need a gradient");
  return *g;
}

void Tape::zero_grads() {
  for (Node& n : nodes_)
    if (!n.grad.empty()) n.grad.fill(0.f);
}

void Tape::clear() { nodes_.clear(); }

}  // namespace stacom
