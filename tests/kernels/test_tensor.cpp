// tests/kernels/test_tensor.cpp — Tensor views and copies, the Arena, the tape's bookkeeping.
#include <doctest/doctest.h>

#include "kernels/arena.h"
#include "kernels/tape.h"
#include "kernels/tensor.h"
#include "tests/test_support.h"

using namespace stacom;

TEST_CASE("tensor views share storage and index correctly") {
  Tensor t({2, 3, 4});
  for (int64_t i = 0; i < t.numel(); ++i) t.data()[i] = float(i);
  CHECK(t.is_contiguous());
  Tensor tr = t.transpose(0, 2);  // (4, 3, 2)
  CHECK(tr.dim(0) == 4);
  CHECK(!tr.is_contiguous());
  CHECK(tr.at(3, 1, 1) == t.at(1, 1, 3));
  Tensor s = t.slice(1, 1, 3);  // (2, 2, 4)
  CHECK(s.at(1, 0, 2) == t.at(1, 1, 2));
  Tensor sel = t.select(0, 1);  // (3, 4)
  CHECK(sel.ndim() == 2);
  CHECK(sel.at(2, 3) == 23.f);
  Tensor c = tr.contiguous();
  CHECK(c.is_contiguous());
  CHECK(c.at(3, 2, 1) == t.at(1, 2, 3));
  Tensor p = t.permute({2, 0, 1});
  CHECK(p.at(3, 1, 2) == t.at(1, 2, 3));
  CHECK(t.reshape({6, -1}).dim(1) == 4);
  CHECK_THROWS(t.reshape({5, -1}));
  CHECK_THROWS(tr.reshape({24}));
  CHECK_THROWS(t.slice(1, 2, 4));
  CHECK_THROWS(Shape({1, 2, 3, 4, 5}));
}

TEST_CASE("copy_from handles strides on both sides") {
  Tensor a = test::random_tensor({3, 5}, 1);
  Tensor b({5, 3});
  b.transpose(0, 1).copy_from(a);
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 5; ++j) CHECK(b.at(j, i) == a.at(i, j));
}

TEST_CASE("arena reuses memory after reset") {
  Arena arena;
  for (int round = 0; round < 3; ++round) {
    for (int i = 0; i < 10; ++i) {
      Tensor t = arena.zeros({1000, 100});
      CHECK(reinterpret_cast<uintptr_t>(t.data()) % 64 == 0);
      CHECK(t.at(999, 99) == 0.f);
    }
    if (round > 0) CHECK(arena.block_count() == 1);  // merged after the first round
    arena.reset();
    CHECK(arena.bytes_in_use() == 0);
  }
}

TEST_CASE("tape propagates needs_grad forward and accumulates gradients") {
  Tape tape;
  Tensor x = Tensor::full({3}, 2.f), w = Tensor::full({3}, 5.f);
  Var vx = tape.input(x, true), vw = tape.constant(w);
  // y = x * w (elementwise), recorded by hand as an op would.
  Tensor y = tape.arena().alloc({3});
  for (int i = 0; i < 3; ++i) y.data()[i] = x.data()[i] * w.data()[i];
  Var vy = tape.record(y, {vx, vw}, [vx, w](Tape& t, const Tensor& dy) {
    if (Tensor* dx = t.grad_for(vx))
      for (int i = 0; i < 3; ++i) dx->data()[i] += dy.data()[i] * w.data()[i];
  });
  // z = y + x: x feeds two ops, so its gradient must accumulate.
  Tensor z = tape.arena().alloc({3});
  for (int i = 0; i < 3; ++i) z.data()[i] = y.data()[i] + x.data()[i];
  Var vz = tape.record(z, {vy, vx}, [vy, vx](Tape& t, const Tensor& dy) {
    for (Var v : {vy, vx})
      if (Tensor* d = t.grad_for(v))
        for (int i = 0; i < 3; ++i) d->data()[i] += dy.data()[i];
  });
  CHECK(tape.needs_grad(vy));
  CHECK(!tape.needs_grad(vw));
  tape.backward(vz);
  CHECK(tape.grad(vx).at(0) == doctest::Approx(6.0));  // w + 1
  CHECK_THROWS(tape.grad(vw));
}
