// engine/sampling/velocity_vjp.cpp — a VelocityVjpFn from a tape recording of the network (see velocity_vjp.h).
#include "engine/sampling/velocity_vjp.h"

#include <memory>
#include <stdexcept>
#include <utility>

#include "kernels/arena.h"

namespace stacom::sampling {

namespace {

// One linearisation point: the state, its tape and the recorded forward.
struct Recording {
  TapeVelocityFn record;
  std::shared_ptr<Arena> arena;  // shared with the VelocityVjpFn that made this recording
  Tensor x;                      // (S, T, 2, 235) own copy: the tape reads it during backward
  float t = 0;
  std::unique_ptr<Tape> tape;
  Var x_var, v_var;
  bool backward_done = false;

  void run_forward() {
    tape = std::make_unique<Tape>(arena.get());
    x_var = tape->input(x, /*needs_grad=*/true);
    v_var = record(*tape, x_var, t);
    if (tape->value(v_var).shape() != x.shape())
      throw std::runtime_error("tape_velocity_vjp: the recording returned " + tape->value(v_var).shape().str() +
                               " for x " + x.shape().str());
  }
};

}  // namespace

VelocityVjpFn tape_velocity_vjp(TapeVelocityFn record) {
  auto arena = std::make_shared<Arena>();
  return [record = std::move(record), arena](const Tensor& x, float t) {
    arena->reset();  // frees the previous linearisation's buffers (documented: valid until the next call)
    auto rec = std::make_shared<Recording>();
    rec->record = record;
    rec->arena = arena;
    rec->x = x.clone();
    rec->t = t;
    rec->run_forward();
    VelocityLinearisation lin;
    lin.v = rec->tape->value(rec->v_var).clone();
    lin.pullback = [rec](const Tensor& u) {
      if (u.shape() != rec->x.shape())
        throw std::invalid_argument("tape_velocity_vjp: u " + u.shape().str() + " vs x " + rec->x.shape().str());
      if (rec->backward_done) rec->tape->zero_grads();  // a further pullback reuses the recorded forward
      rec->backward_done = true;
      rec->tape->backward(rec->v_var, &u);
      return rec->tape->grad(rec->x_var).clone();
    };
    return lin;
  };
}

}  // namespace stacom::sampling
