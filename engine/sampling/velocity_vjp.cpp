// engine/sampling/velocity_vjp.cpp — a VelocityVjpFn from a tape recording of the network (see velocity_vjp.h).
#include "engine/sampling/velocity_vjp.h"

#include <memory>
#include <stdexcept>
#include <utility>

#include "kernels/arena.h"

namespace stacom::sampling {

namespace {

// One linearisation point: the state and the tape holding its recorded forward.
struct Recording {
  std::shared_ptr<Arena> arena;  // shared with the VelocityVjpFn that made this recording
  Tensor x;                      // (S, T, 2, 235) own copy: the tape reads it during backward
  std::unique_ptr<Tape> tape;
  Var x_var, v_var;
};

}  // namespace

VelocityVjpFn tape_velocity_vjp(TapeVelocityFn record) {
  auto arena = std::make_shared<Arena>();
  return [record = std::move(record), arena](const Tensor& x, float t) {
    arena->reset();  // frees the previous linearisation's buffers (documented: valid until the next call)
    auto rec = std::make_shared<Recording>();
    rec->arena = arena;
    rec->x = x.clone();
    rec->tape = std::make_unique<Tape>(arena.get());
    rec->x_var = rec->tape->input(rec->x, /*needs_grad=*/true);
    rec->v_var = record(*rec->tape, rec->x_var, t);
    if (rec->tape->value(rec->v_var).shape() != x.shape())
      throw std::runtime_error("tape_velocity_vjp: the recording returned " +
                               rec->tape->value(rec->v_var).shape().str() + " for x " + x.shape().str());
    VelocityLinearisation lin;
    lin.v = rec->tape->value(rec->v_var).clone();
    lin.pullback = [rec](const Tensor& u) {
      if (u.shape() != rec->x.shape())
        throw std::invalid_argument("tape_velocity_vjp: u " + u.shape().str() + " vs x " + rec->x.shape().str());
      rec->tape->zero_grads();  // every pullback runs on the one recorded forward (nothing to clear the first time)
      rec->tape->backward(rec->v_var, &u);
      return rec->tape->grad(rec->x_var).clone();
    };
    return lin;
  };
}

}  // namespace stacom::sampling
