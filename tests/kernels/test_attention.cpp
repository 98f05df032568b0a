// tests/kernels/test_attention.cpp — multi-head attention: the optimised kernels vs the double
// reference (self/cross, shared or distinct key/value, add_zero_attn, key padding mask, batch_first
// or not, odd sizes), the reference backward vs central differences in double, the fused tape op and
// the inference path vs torch nn.MultiheadAttention fixtures (tools/reference/fixtures_attention.py),
// and 1 vs 2 OpenMP threads bit for bit.
#include <doctest/doctest.h>
#include <omp.h>

#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include "kernels/autodiff/attention.h"
#include "kernels/ops/attention.h"
#include "kernels/ops/reference/attention_ref.h"
#include "kernels/tape.h"
#include "tests/gradient_check.h"
#include "tests/test_support.h"
#include "weights_format/npy.h"

using namespace stacom;

namespace {

std::vector<double> to_double(const Tensor& t) {
  const Tensor c = t.contiguous();
  std::vector<double> v(size_t(c.numel()));
  for (int64_t i = 0; i < c.numel(); ++i) v[size_t(i)] = c.data()[i];
  return v;
}

// The fixture script's hash_uniform (tools/reference/fixtures_attention.py), bit for bit:
// splitmix64's finaliser on seed·φ + (index + 1)·C, 24 bits, scaled to [−a, a).
Tensor hash_uniform(uint64_t seed, const Shape& shape, double a) {
  Tensor t(shape);
  for (int64_t i = 0; i < t.numel(); ++i) {
    uint64_t z = seed * 0x9E3779B97F4A7C15ull + (uint64_t(i) + 1) * 0xBF58476D1CE4E5B9ull;
    z ^= z >> 30;
    z *= 0xBF58476D1CE4E5B9ull;
    z ^= z >> 27;
    z *= 0x94D049BB133111EBull;
    z ^= z >> 31;
    const double u = double(z >> 40) * (1.0 / 16777216.0);
    t.data()[i] = float(a * (2.0 * u - 1.0));
  }
  return t;
}

// The inputs of one configuration, with float and double copies of everything.
struct Problem {
  MhaShape shape;
  MhaInputs inputs = MhaInputs::Distinct;
  Tensor query, key, value;  // torch layout
  Tensor in_w, in_b, out_w, out_b;
  std::vector<uint8_t> mask;  // (B, S) or empty
  Shape q_shape() const {
    return shape.batch_first ? Shape{shape.batch, shape.q_len, shape.embed_dim}
                             : Shape{shape.q_len, shape.batch, shape.embed_dim};
  }
  Shape kv_shape() const {
    return shape.batch_first ? Shape{shape.batch, shape.kv_len, shape.embed_dim}
                             : Shape{shape.kv_len, shape.batch, shape.embed_dim};
  }
  MhaParams params() const {
    MhaParams p;
    p.in_proj_weight = in_w;
    p.in_proj_bias = in_b;
    p.out_proj_weight = out_w;
    p.out_proj_bias = out_b;
    p.num_heads = shape.num_heads;
    p.batch_first = shape.batch_first;
    p.add_zero_attn = shape.add_zero_attn;
    return p;
  }
  const uint8_t* mask_ptr() const { return mask.empty() ? nullptr : mask.data(); }
  const Tensor& k() const { return inputs == MhaInputs::SelfAttention ? query : key; }
  const Tensor& v() const {
    return inputs == MhaInputs::SelfAttention ? query : inputs == MhaInputs::SharedKeyValue ? key : value;
  }
};

Problem make_problem(MhaShape s, MhaInputs inputs, bool masked, uint64_t seed, float value_scale = 1.f) {
  Problem p;
  if (inputs == MhaInputs::SelfAttention) s.kv_len = s.q_len;
  p.shape = s;
  p.inputs = inputs;
  const int64_t E = s.embed_dim;
  p.query = test::random_tensor(p.q_shape(), seed + 1, -value_scale, value_scale);
  p.key = test::random_tensor(p.kv_shape(), seed + 2, -value_scale, value_scale);
  p.value = test::random_tensor(p.kv_shape(), seed + 3, -value_scale, value_scale);
  const float w = 1.f / std::sqrt(float(E));
  p.in_w = test::random_tensor({3 * E, E}, seed + 4, -w, w);
  p.in_b = test::random_tensor({3 * E}, seed + 5, -0.3f, 0.3f);
  p.out_w = test::random_tensor({E, E}, seed + 6, -w, w);
  p.out_b = test::random_tensor({E}, seed + 7, -0.3f, 0.3f);
  if (masked) {
    p.mask.assign(size_t(s.batch * s.kv_len), 0);
    for (int64_t b = 0; b < s.batch; ++b)
      for (int64_t j = 0; j < s.kv_len; ++j)
        p.mask[size_t(b * s.kv_len + j)] = uint8_t((j * 7 + b * 3) % 5 == 1);  // never every key
  }
  return p;
}

struct RefResult {
  std::vector<double> y, dquery, dkey, dvalue;
};

// The double reference on a problem's float inputs, with dy as the output gradient.
RefResult reference(const Problem& p, const std::vector<double>& dy) {
  const auto q = to_double(p.query), k = to_double(p.k()), v = to_double(p.v());
  const auto iw = to_double(p.in_w), ib = to_double(p.in_b), ow = to_double(p.out_w), ob = to_double(p.out_b);
  const MhaWeightsT<double> w{iw.data(), ib.data(), ow.data(), ob.data()};
  RefResult r;
  r.y.resize(q.size());
  mha_forward_ref<double>(p.shape, w, q.data(), k.data(), v.data(), p.mask_ptr(), r.y.data());
  r.dquery.assign(q.size(), 0.0);
  r.dkey.assign(k.size(), 0.0);
  r.dvalue.assign(v.size(), 0.0);
  // Inputs that are one tensor get one accumulator (aliasing pointers), as in autograd.
  double* dq = r.dquery.data();
  double* dk = p.inputs == MhaInputs::SelfAttention ? dq : r.dkey.data();
  double* dv = p.inputs == MhaInputs::SelfAttention ? dq : p.inputs == MhaInputs::SharedKeyValue ? dk : r.dvalue.data();
  mha_backward_ref<double>(p.shape, w, q.data(), k.data(), v.data(), p.mask_ptr(), dy.data(), dq, dk, dv);
  return r;
}

void check_close(const std::vector<double>& got, const std::vector<double>& ref, double tol, const char* what) {
  const auto rep = test::compare(got.data(), ref.data(), int64_t(ref.size()));
  CHECK_MESSAGE(rep.max_abs_diff <= tol * rep.max_abs_ref, what << ": " << rep.str());
}

struct Config {
  const char* name;
  MhaShape shape;
  MhaInputs inputs;
  bool masked;
};

std::vector<Config> configs() {
  auto shape = [](int64_t B, int64_t L, int64_t S, int64_t E, int64_t H, bool bf, bool zero) {
    MhaShape s;
    s.batch = B;
    s.q_len = L;
    s.kv_len = S;
    s.embed_dim = E;
    s.num_heads = H;
    s.batch_first = bf;
    s.add_zero_attn = zero;
    return s;
  };
  return {
      {"self bf zero", shape(2, 5, 5, 12, 3, true, true), MhaInputs::SelfAttention, false},
      {"self seq", shape(3, 17, 17, 16, 4, false, false), MhaInputs::SelfAttention, false},
      {"self bf mask", shape(2, 7, 7, 8, 2, true, false), MhaInputs::SelfAttention, true},
      {"self one token", shape(1, 1, 1, 4, 1, true, false), MhaInputs::SelfAttention, false},
      {"self one token zero", shape(1, 1, 1, 4, 2, false, true), MhaInputs::SelfAttention, false},
      {"shared kv bf zero mask", shape(2, 3, 17, 24, 3, true, true), MhaInputs::SharedKeyValue, true},
      {"shared kv seq", shape(2, 4, 1, 6, 2, false, false), MhaInputs::SharedKeyValue, false},
      {"distinct seq mask", shape(3, 2, 9, 10, 5, false, false), MhaInputs::Distinct, true},
      {"distinct bf zero", shape(1, 33, 3, 16, 8, true, true), MhaInputs::Distinct, false},
      {"release-like heads", shape(1, 9, 12, 128, 2, true, true), MhaInputs::SharedKeyValue, false},
  };
}

}  // namespace

TEST_CASE("mha optimised forward and backward match the double reference") {
  uint64_t seed = 1000;
  for (const Config& c : configs())
    for (float value_scale : {1.f, 30.f}) {
      CAPTURE(std::string(c.name));
      CAPTURE(value_scale);
      const Problem p = make_problem(c.shape, c.inputs, c.masked, seed += 10, value_scale);
      const MhaShape& s = p.shape;
      const Tensor dy = test::random_tensor(p.q_shape(), seed + 9);
      const RefResult ref = reference(p, to_double(dy));
      const MhaParams params = p.params();
      const MhaWeights w = mha_weights_of(params, "test");
      Arena arena;
      Tensor y(p.q_shape());
      MhaSaved saved;
      mha_forward_f32(s, w, c.inputs, p.query.data(), p.k().data(), p.v().data(), p.mask_ptr(), y.data(), arena,
                      &saved);
      check_close(to_double(y), ref.y, 1e-5, "y");
      // The saved probabilities: rows sum to 1, masked keys exactly 0.
      for (int64_t row = 0; row < s.batch * s.num_heads * s.q_len; ++row) {
        const float* pr = saved.probs + row * s.key_count();
        double sum = 0;
        for (int64_t j = 0; j < s.key_count(); ++j) sum += pr[j];
        CHECK(sum == doctest::Approx(1.0).epsilon(1e-5));
        if (c.masked) {
          const int64_t b = row / (s.num_heads * s.q_len);
          for (int64_t j = 0; j < s.kv_len; ++j)
            if (p.mask[size_t(b * s.kv_len + j)]) CHECK(pr[j] == 0.f);
        }
      }
      // Backward, ADDING onto non-zero accumulators.
      Tensor dq = Tensor::full(p.q_shape(), 0.5f), dk = Tensor::full(p.kv_shape(), 0.5f),
             dv = Tensor::full(p.kv_shape(), 0.5f);
      mha_backward_f32(s, w, c.inputs, saved, dy.data(), dq.data(), dk.data(), dv.data(), arena);
      auto minus_half = [](std::vector<double> v) {
        for (double& x : v) x -= 0.5;
        return v;
      };
      check_close(minus_half(to_double(dq)), ref.dquery, 1e-4, "dquery");
      if (c.inputs != MhaInputs::SelfAttention) check_close(minus_half(to_double(dk)), ref.dkey, 1e-4, "dkey");
      if (c.inputs == MhaInputs::Distinct) check_close(minus_half(to_double(dv)), ref.dvalue, 1e-4, "dvalue");
      // Only the query's gradient (keys/values constant, e.g. object tokens): the key/value work is skipped.
      if (c.inputs != MhaInputs::SelfAttention) {
        Tensor dq_only(p.q_shape());
        mha_backward_f32(s, w, c.inputs, saved, dy.data(), dq_only.data(), nullptr, nullptr, arena);
        check_close(to_double(dq_only), ref.dquery, 1e-4, "dquery alone");
      }
      // The inference path gives the same bits as the training forward.
      Tensor y_inf;
      mha_inference_f32(params, p.query, p.k(), p.v(), p.mask_ptr(), y_inf, arena);
      CHECK(std::memcmp(y_inf.data(), y.data(), size_t(y.numel()) * sizeof(float)) == 0);
    }
}

TEST_CASE("mha reference backward matches central differences in double") {
  uint64_t seed = 5000;
  for (const Config& c : configs()) {
    if (c.shape.embed_dim > 24 || c.shape.q_len > 9) continue;  // keep the O(n²) differences quick
    CAPTURE(std::string(c.name));
    const Problem p = make_problem(c.shape, c.inputs, c.masked, seed += 10);
    const MhaShape& s = p.shape;
    const auto iw = to_double(p.in_w), ib = to_double(p.in_b), ow = to_double(p.out_w), ob = to_double(p.out_b);
    const MhaWeightsT<double> w{iw.data(), ib.data(), ow.data(), ob.data()};
    std::vector<double> q = to_double(p.query), k = to_double(p.key), v = to_double(p.value);
    const std::vector<double> r = test::random_doubles(q.size(), seed + 1);
    // Which tensors the three roles read: self-attention reads q three times, shared k twice.
    auto loss = [&](const std::vector<double>& qq, const std::vector<double>& kk, const std::vector<double>& vv) {
      const double* kp = c.inputs == MhaInputs::SelfAttention ? qq.data() : kk.data();
      const double* vp = c.inputs == MhaInputs::SelfAttention    ? qq.data()
                         : c.inputs == MhaInputs::SharedKeyValue ? kk.data()
                                                                 : vv.data();
      std::vector<double> y(qq.size());
      mha_forward_ref<double>(s, w, qq.data(), kp, vp, p.mask_ptr(), y.data());
      double l = 0;
      for (size_t i = 0; i < y.size(); ++i) l += y[i] * r[i];
      return l;
    };
    std::vector<double> dq(q.size(), 0.0), dk(k.size(), 0.0), dv(v.size(), 0.0);
    {
      double* dkp = c.inputs == MhaInputs::SelfAttention ? dq.data() : dk.data();
      double* dvp = c.inputs == MhaInputs::SelfAttention    ? dq.data()
                    : c.inputs == MhaInputs::SharedKeyValue ? dk.data()
                                                            : dv.data();
      const double* kp = c.inputs == MhaInputs::SelfAttention ? q.data() : k.data();
      const double* vp = c.inputs == MhaInputs::SelfAttention    ? q.data()
                         : c.inputs == MhaInputs::SharedKeyValue ? k.data()
                                                                 : v.data();
      mha_backward_ref<double>(s, w, q.data(), kp, vp, p.mask_ptr(), r.data(), dq.data(), dkp, dvp);
    }
    // x is one of q, k, v; loss reads all three.
    auto numeric = [&](std::vector<double>& x) {
      return test::numeric_gradient(
          x, [&] { return loss(q, k, v); }, 1e-6);
    };
    check_close(dq, numeric(q), 1e-7, "dquery vs central differences");
    if (c.inputs != MhaInputs::SelfAttention) check_close(dk, numeric(k), 1e-7, "dkey vs central differences");
    if (c.inputs == MhaInputs::Distinct) check_close(dv, numeric(v), 1e-7, "dvalue vs central differences");
  }
}

namespace {

// A fixture's parameters: stored, or regenerated from hash seeds for the large cases.
MhaParams fixture_params(const wf::NpzReader& npz, int64_t E) {
  const auto meta = npz.read("meta").to_int64();
  MhaParams p;
  p.num_heads = meta[0];
  p.batch_first = meta[1] != 0;
  p.add_zero_attn = meta[2] != 0;
  if (npz.has("in_proj_weight")) {
    p.in_proj_weight = npz.read("in_proj_weight").to_tensor();
    p.in_proj_bias = npz.read("in_proj_bias").to_tensor();
    p.out_proj_weight = npz.read("out_proj_weight").to_tensor();
    p.out_proj_bias = npz.read("out_proj_bias").to_tensor();
  } else {
    const auto seeds = npz.read("hash_seeds").to_int64();
    const auto scales = npz.read("hash_scales").to_float32();
    p.in_proj_weight = hash_uniform(uint64_t(seeds[0]), {3 * E, E}, scales[0]);
    p.in_proj_bias = hash_uniform(uint64_t(seeds[1]), {3 * E}, scales[1]);
    p.out_proj_weight = hash_uniform(uint64_t(seeds[2]), {E, E}, scales[2]);
    p.out_proj_bias = hash_uniform(uint64_t(seeds[3]), {E}, scales[3]);
  }
  return p;
}

void check_fixture_tensor(const Tensor& got, const Tensor& ref, double tol, const std::string& what) {
  REQUIRE_MESSAGE(got.shape() == ref.shape(), what << ": shape " << got.shape().str() << " vs " << ref.shape().str());
  const auto rep = test::compare(got, ref);
  CHECK_MESSAGE(rep.max_abs_diff <= tol * rep.max_abs_ref, what << ": " << rep.str());
}

}  // namespace

TEST_CASE("mha tape op and inference path match torch nn.MultiheadAttention fixtures") {
  for (const char* name :
       {"self_bf_zero", "self_seq_plain", "self_bf_mask", "cross_kv_bf_zero_mask", "cross_kv_seq_zero",
        "cross_distinct_seq_mask", "cross_distinct_bf_zero", "self_bf_256", "cross_kv_bf_zero_512"}) {
    CAPTURE(std::string(name));
    wf::NpzReader npz(test::fixture_path(std::string("kernels/mha_") + name + ".npz"));
    const int mode = int(npz.read("meta").to_int64()[3]);
    const Tensor query = npz.read("query").to_tensor();
    const MhaParams p = fixture_params(npz, query.dim(2));
    const Tensor key = mode >= 1 ? npz.read("key").to_tensor() : query;
    const Tensor value = mode == 2 ? npz.read("value").to_tensor() : key;
    std::vector<uint8_t> mask;
    if (npz.has("key_padding_mask"))
      for (int64_t m : npz.read("key_padding_mask").to_int64()) mask.push_back(uint8_t(m));
    const uint8_t* mask_ptr = mask.empty() ? nullptr : mask.data();
    const Tensor r = npz.read("r").to_tensor();
    Tape tape;
    Var vq = tape.input(query, true);
    Var vk = mode >= 1 ? tape.input(key, true) : vq;
    Var vv = mode == 2 ? tape.input(value, true) : vk;
    Var vy = multi_head_attention(tape, vq, vk, vv, p, mask_ptr);
    tape.backward(vy, &r);  // dL/dy = r for L = Σ y·r
    check_fixture_tensor(tape.value(vy), npz.read("y").to_tensor(), 1e-5, "y");
    check_fixture_tensor(tape.grad(vq), npz.read("dquery").to_tensor(), 1e-4, "dquery");
    if (mode >= 1) check_fixture_tensor(tape.grad(vk), npz.read("dkey").to_tensor(), 1e-4, "dkey");
    if (mode == 2) check_fixture_tensor(tape.grad(vv), npz.read("dvalue").to_tensor(), 1e-4, "dvalue");
    Arena arena;
    Tensor y_inf;
    mha_inference_f32(p, query, key, value, mask_ptr, y_inf, arena);
    check_fixture_tensor(y_inf, npz.read("y").to_tensor(), 1e-5, "inference y");
  }
}

TEST_CASE("mha at the release's size (E 512, 8 heads, 128 tokens + zero key) matches torch") {
  wf::NpzReader npz(test::fixture_path("kernels/mha_release_self_512.npz"));
  const auto dims = npz.read("dims").to_int64();
  const int64_t B = dims[0], T = dims[1], E = dims[2];
  const auto seeds = npz.read("hash_seeds").to_int64();
  const auto scales = npz.read("hash_scales").to_float32();
  // The hash must reproduce the script's values bit for bit before anything else means something.
  const Tensor check = npz.read("hash_check").to_tensor();
  const Tensor mine = hash_uniform(uint64_t(seeds[0]), {8}, scales[0]);
  REQUIRE(std::memcmp(check.data(), mine.data(), 8 * sizeof(float)) == 0);
  const MhaParams p = fixture_params(npz, E);
  const Tensor x = hash_uniform(uint64_t(seeds[4]), {B, T, E}, scales[4]);
  const Tensor r = hash_uniform(uint64_t(seeds[5]), {B, T, E}, scales[5]);
  Tape tape;
  Var vx = tape.input(x, true);
  Var vy = multi_head_attention(tape, vx, vx, vx, p);
  tape.backward(vy, &r);
  const auto rows = npz.read("rows").to_int64();
  Tensor y_rows({int64_t(rows.size()), E}), dx_rows({int64_t(rows.size()), E});
  for (size_t i = 0; i < rows.size(); ++i)
    for (int64_t e = 0; e < E; ++e) {
      y_rows.at(int64_t(i), e) = tape.value(vy).at(0, rows[i], e);
      dx_rows.at(int64_t(i), e) = tape.grad(vx).at(0, rows[i], e);
    }
  check_fixture_tensor(y_rows, npz.read("y_rows").to_tensor(), 1e-5, "y rows");
  check_fixture_tensor(dx_rows, npz.read("dquery_rows").to_tensor(), 1e-4, "dquery rows");
}

TEST_CASE("mha gives the same bits with 1 and 2 OpenMP threads") {
  MhaShape s;
  s.batch = 2;
  s.q_len = 40;
  s.kv_len = 40;
  s.embed_dim = 64;
  s.num_heads = 8;
  s.batch_first = true;
  s.add_zero_attn = true;
  for (MhaInputs inputs : {MhaInputs::SelfAttention, MhaInputs::SharedKeyValue}) {
    const Problem p = make_problem(s, inputs, true, 77);
    const MhaParams params = p.params();
    const MhaWeights w = mha_weights_of(params, "test");
    const Tensor dy = test::random_tensor(p.q_shape(), 78);
    Tensor y[2] = {Tensor(p.q_shape()), Tensor(p.q_shape())};
    Tensor dq[2] = {Tensor(p.q_shape()), Tensor(p.q_shape())}, dk[2] = {Tensor(p.kv_shape()), Tensor(p.kv_shape())};
    const int saved_threads = omp_get_max_threads();
    for (int t = 0; t < 2; ++t) {
      omp_set_num_threads(t + 1);
      Arena arena;
      MhaSaved saved;
      mha_forward_f32(p.shape, w, inputs, p.query.data(), p.k().data(), p.v().data(), p.mask_ptr(), y[t].data(), arena,
                      &saved);
      mha_backward_f32(p.shape, w, inputs, saved, dy.data(), dq[t].data(), dk[t].data(), nullptr, arena);
    }
    omp_set_num_threads(saved_threads);
    CHECK(std::memcmp(y[0].data(), y[1].data(), size_t(y[0].numel()) * sizeof(float)) == 0);
    CHECK(std::memcmp(dq[0].data(), dq[1].data(), size_t(dq[0].numel()) * sizeof(float)) == 0);
    CHECK(std::memcmp(dk[0].data(), dk[1].data(), size_t(dk[0].numel()) * sizeof(float)) == 0);
  }
}

TEST_CASE("mha rejects bad shapes and fully masked batch items with clear errors") {
  MhaShape s;
  s.batch = 1;
  s.q_len = 3;
  s.kv_len = 3;
  s.embed_dim = 8;
  s.num_heads = 2;
  const Problem p = make_problem(s, MhaInputs::Distinct, false, 90);
  MhaParams params = p.params();
  Arena arena;
  Tensor y;
  // Every key masked without a zero key: torch would return NaN; we refuse.
  std::vector<uint8_t> all_masked(3, 1);
  CHECK_THROWS_WITH_AS(mha_inference_f32(params, p.query, p.key, p.value, all_masked.data(), y, arena),
                       doctest::Contains("masks every key"), std::invalid_argument);
  // With add_zero_attn the zero key is never masked: defined, and equal to attending to nothing but it.
  params.add_zero_attn = true;
  Tensor y_zero;
  mha_inference_f32(params, p.query, p.key, p.value, all_masked.data(), y_zero, arena);
  for (int64_t t = 0; t < 3; ++t)  // P is one-hot on the zero key: ctx = 0, y = out_proj bias
    for (int64_t e = 0; e < 8; ++e) CHECK(y_zero.at(0, t, e) == doctest::Approx(p.out_b.at(e)).epsilon(1e-6));
  params.num_heads = 3;  // 8 is not divisible by 3
  CHECK_THROWS_WITH_AS(mha_inference_f32(params, p.query, p.key, p.value, nullptr, y, arena),
                       doctest::Contains("divisible"), std::invalid_argument);
  params.num_heads = 2;
  const Tensor wrong_e = test::random_tensor({1, 3, 7}, 1);
  CHECK_THROWS_WITH_AS(mha_inference_f32(params, wrong_e, p.key, p.value, nullptr, y, arena),
                       doctest::Contains("query"), std::invalid_argument);
  params.out_proj_bias = test::random_tensor({7}, 2);
  CHECK_THROWS_WITH_AS(mha_inference_f32(params, p.query, p.key, p.value, nullptr, y, arena),
                       doctest::Contains("out_proj_bias"), std::invalid_argument);
}
