// tests/kernels/test_shape.cpp — concat / slice / select / reshape / transpose / permute / index_select:
// kernels vs naive references (exact), backward vs central differences in double (through the
// reference maps), tape ops vs torch fixtures (torch.cat, slicing, permute, index_select), view-ness,
// errors, and 1 vs 2 threads bit for bit.
#include <doctest/doctest.h>

#include <cstring>

#include "kernels/autodiff/shape.h"
#include "kernels/ops/reference/shape_ref.h"
#include "kernels/ops/shape.h"
#include "tests/kernels/test_dense_support.h"

using namespace stacom;

TEST_CASE("concat and index_select kernels equal their references") {
  for (int64_t inner : {1, 3, 17}) {
    const int64_t outer = 5;
    const std::vector<int64_t> lens = {1, 17, 3};
    std::vector<Tensor> ins;
    std::vector<const float*> ptrs;
    for (size_t k = 0; k < lens.size(); ++k) {
      ins.push_back(test::wide_range_tensor({outer * lens[k] * inner}, 10 + k));
      ptrs.push_back(ins.back().data());
    }
    const int64_t total = 21;
    Tensor y({outer * total * inner}), yr({outer * total * inner});
    concat_forward_f32(ptrs.data(), lens.data(), 3, outer, inner, y.data());
    ref::concat_forward_ref<float>(ptrs, lens, outer, inner, yr.data());
    CHECK(std::memcmp(y.data(), yr.data(), size_t(y.numel()) * 4) == 0);
    std::vector<Tensor> g, gr;
    std::vector<float*> gp, grp;
    for (size_t k = 0; k < lens.size(); ++k) {
      g.emplace_back(Shape{outer * lens[k] * inner});
      gr.emplace_back(Shape{outer * lens[k] * inner});
      gp.push_back(g.back().data());
      grp.push_back(gr.back().data());
    }
    concat_backward_f32(y.data(), lens.data(), 3, outer, inner, gp.data());
    ref::concat_backward_ref<float>(y.data(), lens, outer, inner, grp);
    for (size_t k = 0; k < lens.size(); ++k) {
      CHECK(std::memcmp(g[k].data(), gr[k].data(), size_t(g[k].numel()) * 4) == 0);
      CHECK(std::memcmp(g[k].data(), ins[k].data(), size_t(g[k].numel()) * 4) == 0);  // the blocks come back
    }

    const int64_t n = 255;
    const std::vector<int64_t> index = {0, 254, 17, 17, 3, 254, 100};
    const int64_t m = int64_t(index.size());
    const Tensor x = test::wide_range_tensor({outer * n * inner}, 3);
    Tensor s({outer * m * inner}), sr({outer * m * inner}), dx({x.numel()}), dxr({x.numel()});
    index_select_forward_f32(x.data(), outer, n, inner, index.data(), m, s.data());
    ref::index_select_forward_ref<float>(x.data(), outer, n, inner, index.data(), m, sr.data());
    CHECK(std::memcmp(s.data(), sr.data(), size_t(s.numel()) * 4) == 0);
    index_select_backward_f32(s.data(), outer, n, inner, index.data(), m, dx.data());
    ref::index_select_backward_ref<float>(s.data(), outer, n, inner, index.data(), m, dxr.data());
    CHECK(std::memcmp(dx.data(), dxr.data(), size_t(dx.numel()) * 4) == 0);
  }
}

TEST_CASE("permute tape op equals the naive reference for every order of a 4-D tensor") {
  const Tensor x = test::random_tensor({2, 3, 4, 5}, 1);
  std::vector<int> order = {0, 1, 2, 3};
  do {
    Tape tape;
    const Var vx = tape.input(x, true);
    const Var vy = permute(tape, vx, order);
    Tensor yr(tape.value(vy).shape());
    ref::permute_forward_ref<float>(x.data(), {2, 3, 4, 5}, order, yr.data());
    CHECK(std::memcmp(tape.value(vy).data(), yr.data(), size_t(yr.numel()) * 4) == 0);
    // Backward with dy = y gives back x exactly (a permutation moves each element once).
    tape.backward(vy, &yr);
    CHECK(std::memcmp(tape.grad(vx).data(), x.data(), size_t(x.numel()) * 4) == 0);
  } while (std::next_permutation(order.begin(), order.end()));
}

TEST_CASE("shape ops: backward vs central differences in double (Σ y·r is linear in x)") {
  // The tape runs in float32, so check it against the exact map of each op: d(Σ y·r)/dx[i] is the sum
  // of the r entries x[i] landed in. Computed independently through the double references.
  const Shape xs{3, 4, 5};
  const size_t n = size_t(xs.numel());
  std::vector<double> x(n);
  for (size_t i = 0; i < n; ++i) x[i] = double(i) * 0.25 - 3.0;
  const std::vector<int64_t> index = {4, 0, 4, 2};
  const auto sel = [&](const std::vector<double>& in) {  // index_select along dim 2
    std::vector<double> y(3 * 4 * 4);
    ref::index_select_forward_ref<double>(in.data(), 12, 5, 1, index.data(), 4, y.data());
    return y;
  };
  const std::vector<double> r = test::random_doubles(48, 2);
  std::vector<double> g(n, 0.0);
  ref::index_select_backward_ref<double>(r.data(), 12, 5, 1, index.data(), 4, g.data());
  CHECK(test::gradient_check(sel, x, r, g) <= 1e-8);
  // The float tape gives the same gradient (to float rounding of the r sums).
  Tape tape;
  Tensor xf(xs);
  for (size_t i = 0; i < n; ++i) xf.data()[i] = float(x[i]);
  const Var vx = tape.input(xf, true);
  const Var vy = index_select(tape, vx, 2, index);
  Tensor rf({3, 4, 4});
  for (size_t i = 0; i < 48; ++i) rf.data()[i] = float(r[i]);
  tape.backward(vy, &rf);
  for (size_t i = 0; i < n; ++i) CHECK(double(tape.grad(vx).data()[i]) == doctest::Approx(g[i]).epsilon(1e-6));
}

TEST_CASE("shape ops: tape ops vs torch fixtures") {
  {
    const auto z = test::open_kernel_fixture("shape_concat_dim1");
    const Tensor a = test::fixture_tensor(z, "a"), b = test::fixture_tensor(z, "b"), c = test::fixture_tensor(z, "c"),
                 r = test::fixture_tensor(z, "r");
    Tape tape;
    const Var va = tape.input(a, true), vb = tape.input(b, false), vc = tape.input(c, true);
    const Var vy = concat(tape, {va, vb, vc}, 1);
    test::check_close(tape.value(vy), test::fixture_tensor(z, "y"), 0.0, "concat y");
    tape.backward(vy, &r);
    test::check_close(tape.grad(va), test::fixture_tensor(z, "da"), 0.0, "concat da");
    test::check_close(tape.grad(vc), test::fixture_tensor(z, "dc"), 0.0, "concat dc");
  }
  {
    const auto z = test::open_kernel_fixture("shape_permute_2031");
    const Tensor x = test::fixture_tensor(z, "x"), r = test::fixture_tensor(z, "r");
    std::vector<int> order;
    for (int64_t o : test::fixture_ints(z, "order")) order.push_back(int(o));
    Tape tape;
    const Var vx = tape.input(x, true);
    const Var vy = permute(tape, vx, order);
    test::check_close(tape.value(vy), test::fixture_tensor(z, "y"), 0.0, "permute y");
    tape.backward(vy, &r);
    test::check_close(tape.grad(vx), test::fixture_tensor(z, "dx"), 0.0, "permute dx");
  }
  {
    const auto z = test::open_kernel_fixture("shape_slice_two_dims");  // x[:, 1:3, :, 2:5]
    const Tensor x = test::fixture_tensor(z, "x"), r = test::fixture_tensor(z, "r");
    Tape tape;
    const Var vx = tape.input(x, true);
    const Var vy = slice(tape, slice(tape, vx, 1, 1, 3), -1, 2, 5);
    test::check_close(tape.value(vy), test::fixture_tensor(z, "y"), 0.0, "slice y");
    tape.backward(vy, &r);
    test::check_close(tape.grad(vx), test::fixture_tensor(z, "dx"), 0.0, "slice dx");
  }
  {
    const auto z = test::open_kernel_fixture("shape_index_select_dim2");
    const Tensor x = test::fixture_tensor(z, "x"), r = test::fixture_tensor(z, "r");
    Tape tape;
    const Var vx = tape.input(x, true);
    const Var vy = index_select(tape, vx, 2, test::fixture_ints(z, "index"));
    test::check_close(tape.value(vy), test::fixture_tensor(z, "y"), 0.0, "index_select y");
    tape.backward(vy, &r);
    // Repeated indices sum several r entries: float rounding, within the gradient tolerance.
    test::check_close(tape.grad(vx), test::fixture_tensor(z, "dx"), test::kGradTol, "index_select dx");
  }
}

TEST_CASE("shape ops: views where no copy is needed, transpose / select / reshape round trips") {
  const Tensor x = test::random_tensor({4, 3, 2}, 5);
  Tape tape;
  const Var vx = tape.input(x, true);
  const Var first_rows = slice(tape, vx, 0, 1, 3);  // contiguous: a view of x
  CHECK(tape.value(first_rows).data() == x.data() + 6);
  const Var flat = reshape(tape, vx, {-1});
  CHECK(tape.value(flat).data() == x.data());
  const Var t = transpose(tape, vx, 0, 2);  // (2, 3, 4)
  CHECK(tape.value(t).at(1, 2, 3) == x.at(3, 2, 1));
  const Var s = select(tape, vx, 1, 2);  // (4, 2)
  CHECK(tape.value(s).shape() == Shape({4, 2}));
  CHECK(tape.value(s).at(3, 1) == x.at(3, 2, 1));
  // d/dx of Σ first_rows + Σ t + Σ s: every path adds its ones into the same accumulator.
  const Var total = concat(tape, {reshape(tape, first_rows, {-1}), reshape(tape, t, {-1}), reshape(tape, s, {-1})}, 0);
  tape.backward(total);
  const Tensor& g = tape.grad(vx);
  for (int64_t i = 0; i < 4; ++i)
    for (int64_t j = 0; j < 3; ++j)
      for (int64_t k = 0; k < 2; ++k) {
        const float want = 1.f + ((i == 1 || i == 2) ? 1.f : 0.f) + (j == 2 ? 1.f : 0.f);
        CHECK(g.at(i, j, k) == want);
      }
}

TEST_CASE("shape ops: bad arguments are clear errors") {
  Tape tape;
  const Var vx = tape.input(Tensor({2, 3}), true), vy = tape.input(Tensor({2, 4}), true);
  CHECK_THROWS_WITH_AS(concat(tape, {vx, vy}, 0), doctest::Contains("incompatible"), std::invalid_argument);
  CHECK_THROWS_WITH_AS(slice(tape, vx, 1, 2, 5), doctest::Contains("out of range"), std::invalid_argument);
  CHECK_THROWS_WITH_AS(index_select(tape, vx, 1, {0, 3}), doctest::Contains("index[1] = 3"), std::invalid_argument);
  CHECK_THROWS_WITH_AS(permute(tape, vx, {0, 0}), doctest::Contains("not a permutation"), std::invalid_argument);
  CHECK_THROWS_AS(reshape(tape, vx, {4, 2}), std::invalid_argument);
  CHECK_THROWS_AS(select(tape, vx, 0, 2), std::invalid_argument);
}

TEST_CASE("shape ops: 1 vs 2 threads bit for bit") {
  const Tensor x = test::random_tensor({8, 64, 130}, 7);
  const std::vector<int64_t> index = {5, 5, 0, 63, 12};
  test::check_threads_bitwise(
      [&](std::vector<float>& o) {
        Tape tape;
        const Var vx = tape.input(x, true);
        const Var a = permute(tape, vx, {2, 0, 1});
        const Var b = index_select(tape, vx, 1, index);
        const Var c = concat(tape, {reshape(tape, a, {-1}), reshape(tape, b, {-1})}, 0);
        const Tensor dy = test::random_tensor(tape.value(c).shape(), 8);
        tape.backward(c, &dy);
        o = test::to_vector(tape.value(c));
        const std::vector<float> g = test::to_vector(tape.grad(vx));
        o.insert(o.end(), g.begin(), g.end());
      },
      "permute + index_select + concat");
}
