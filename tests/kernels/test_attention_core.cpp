// tests/kernels/test_attention_core.cpp — the fused attention core (kernels/ops/attention.h,
// attention_core_forward_f32 / attention_core_serial_f32) on already projected q, k, v views:
// against a double reference at odd sizes, including several k-blocks over the keys (S above 1.25 ×
// every kernel's kc) and over the head dimension, strided views (a fused qkv row) and keys/values
// shared by every batch item (batch stride 0, the object tokens); the serial batch-range form, with
// and without kept probabilities, and 1 vs 2 threads, all bit for bit.
#include <doctest/doctest.h>
#include <omp.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

#include "kernels/arena.h"
#include "kernels/ops/attention.h"
#include "tests/test_support.h"

using namespace stacom;

namespace {

struct CoreCase {
  const char* name;
  int64_t batch, L, S, E, H;
  bool zero_attn, masked, shared_kv;  // shared_kv: one K/V sequence for every batch item
  int64_t row_pad;                    // extra floats per row of q, k, v, ctx (views of wider rows)
};

const CoreCase kCases[] = {
    {"release self-attention", 2, 128, 128, 512, 8, true, false, false, 0},
    {"release object keys shared", 2, 128, 128, 512, 8, true, false, true, 1024},
    {"odd sizes, mask", 3, 37, 19, 24, 3, false, true, false, 5},
    {"long keys: several k-blocks over S", 1, 21, 700, 32, 2, true, true, false, 0},
    {"wide heads: several k-blocks over D", 2, 9, 11, 1400, 2, true, false, true, 3},
    {"one query, one key", 1, 1, 1, 4, 1, false, false, false, 0},
};

struct CoreData {
  MhaShape shape;
  int64_t ld = 0;                   // row stride of every view
  std::vector<float> q, k, v, ctx;  // q, ctx: (B, L, ld); k, v: (B or 1, S, ld)
  std::vector<uint8_t> mask;        // (B, S) or empty
  bool shared = false;
  explicit CoreData(const CoreCase& c, uint64_t seed) : shared(c.shared_kv) {
    shape.batch = c.batch;
    shape.q_len = c.L;
    shape.kv_len = c.S;
    shape.embed_dim = c.E;
    shape.num_heads = c.H;
    shape.add_zero_attn = c.zero_attn;
    ld = c.E + c.row_pad;
    const int64_t kv_batches = c.shared_kv ? 1 : c.batch;
    // Logit scale about 3 (q, k in ±2 over D terms, times 1/√D): softmax far from uniform.
    const Tensor tq = test::random_tensor({c.batch * c.L * ld}, seed, -2.f, 2.f);
    const Tensor tk = test::random_tensor({kv_batches * c.S * ld}, seed + 1, -2.f, 2.f);
    const Tensor tv = test::random_tensor({kv_batches * c.S * ld}, seed + 2);
    q.assign(tq.data(), tq.data() + tq.numel());
    k.assign(tk.data(), tk.data() + tk.numel());
    v.assign(tv.data(), tv.data() + tv.numel());
    ctx.assign(size_t(c.batch * c.L * ld), -7.f);  // padding columns must stay -7
    if (c.masked) {
      mask.assign(size_t(c.batch * c.S), 0);
      for (int64_t b = 0; b < c.batch; ++b)
        for (int64_t j = 0; j < c.S; ++j) mask[size_t(b * c.S + j)] = uint8_t((j * 7 + b) % 3 == 0 && j > 0);
    }
  }
  int64_t kv_batch_stride() const { return shared ? 0 : shape.kv_len * ld; }
  SeqView qv() { return {q.data(), shape.q_len * ld, ld}; }
  SeqView kv() { return {k.data(), kv_batch_stride(), ld}; }
  SeqView vv() { return {v.data(), kv_batch_stride(), ld}; }
  SeqView cv(std::vector<float>& out) { return {out.data(), shape.q_len * ld, ld}; }
  const uint8_t* mask_ptr() const { return mask.empty() ? nullptr : mask.data(); }

  // ctx in double: per (b, h, i) softmax over the S keys (+ the zero key) of (q/√D)·k, then P·v.
  std::vector<double> reference() const {
    const int64_t B = shape.batch, L = shape.q_len, S = shape.kv_len, H = shape.num_heads, D = shape.head_dim();
    std::vector<double> out(size_t(B * L * ld), -7.0);
    std::vector<double> logit(size_t(S + 1));
    for (int64_t b = 0; b < B; ++b) {
      const int64_t kb = shared ? 0 : b;
      for (int64_t h = 0; h < H; ++h)
        for (int64_t i = 0; i < L; ++i) {
          double mx = shape.add_zero_attn ? 0.0 : -std::numeric_limits<double>::infinity();
          for (int64_t j = 0; j < S; ++j) {
            double dot = 0;
            for (int64_t e = 0; e < D; ++e)
              dot += double(q[size_t((b * L + i) * ld + h * D + e)]) * double(k[size_t((kb * S + j) * ld + h * D + e)]);
            const bool off = !mask.empty() && mask[size_t(b * S + j)];
            logit[size_t(j)] = off ? -std::numeric_limits<double>::infinity() : dot / std::sqrt(double(D));
            mx = std::max(mx, logit[size_t(j)]);
          }
          double sum = shape.add_zero_attn ? std::exp(-mx) : 0.0;
          for (int64_t j = 0; j < S; ++j) sum += (logit[size_t(j)] = std::exp(logit[size_t(j)] - mx));
          for (int64_t e = 0; e < D; ++e) {
            double acc = 0;
            for (int64_t j = 0; j < S; ++j)
              acc += logit[size_t(j)] / sum * double(v[size_t((kb * S + j) * ld + h * D + e)]);
            out[size_t((b * L + i) * ld + h * D + e)] = acc;
          }
        }
    }
    return out;
  }
};

std::vector<float> run_forward(CoreData& d, float* probs = nullptr) {
  std::vector<float> out = d.ctx;
  Arena arena;
  attention_core_forward_f32(d.shape, d.qv(), d.kv(), d.vv(), d.mask_ptr(), probs, d.cv(out), arena);
  return out;
}

bool same_bits(const std::vector<float>& a, const std::vector<float>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(float)) == 0;
}

}  // namespace

TEST_CASE("attention core vs the double reference (k-blocks over S and D, strided and shared views)") {
  uint64_t seed = 300;
  for (const CoreCase& c : kCases) {
    CAPTURE(std::string(c.name));
    CoreData d(c, seed += 10);
    const std::vector<float> out = run_forward(d);
    const std::vector<double> ref = d.reference();
    double max_diff = 0, max_ref = 0;
    bool padding_intact = true;
    for (size_t i = 0; i < out.size(); ++i) {
      if (int64_t(i % size_t(d.ld)) >= c.E) {
        padding_intact &= out[i] == -7.f;
        continue;
      }
      max_diff = std::max(max_diff, std::isnan(out[i]) ? INFINITY : std::fabs(double(out[i]) - ref[i]));
      max_ref = std::max(max_ref, std::fabs(ref[i]));
    }
    INFO("max|diff|=" << max_diff << " max|ref|=" << max_ref);
    CHECK(max_diff <= 1e-5 * max_ref);
    CHECK(padding_intact);
  }
}

TEST_CASE("attention core: serial batch ranges, kept probabilities and 1 vs 2 threads give the same bits") {
  uint64_t seed = 800;
  const int saved_threads = omp_get_max_threads();
  for (const CoreCase& c : kCases) {
    CAPTURE(std::string(c.name));
    CoreData d(c, seed += 10);
    omp_set_num_threads(1);
    const std::vector<float> one = run_forward(d);
    omp_set_num_threads(2);
    const std::vector<float> two = run_forward(d);
    CHECK(same_bits(one, two));
    // With the probabilities kept (the training forward): same context; rows of P sum to 1.
    std::vector<float> probs(size_t(c.batch * c.H * c.L * d.shape.key_count()));
    const std::vector<float> kept = run_forward(d, probs.data());
    CHECK(same_bits(one, kept));
    double worst_sum = 0;
    for (int64_t r = 0; r < c.batch * c.H * c.L; ++r) {
      double sum = 0;
      for (int64_t j = 0; j < d.shape.key_count(); ++j) sum += probs[size_t(r * d.shape.key_count() + j)];
      worst_sum = std::max(worst_sum, std::fabs(sum - 1.0));
    }
    CHECK(worst_sum <= 1e-5);
    // The serial form over two batch ranges, each with its own scratch.
    std::vector<float> serial = d.ctx;
    const int64_t split = c.batch / 2;
    std::vector<float> scratch(size_t(attention_core_scratch_floats(d.shape) + 16));
    float* aligned = reinterpret_cast<float*>((reinterpret_cast<uintptr_t>(scratch.data()) + 63) / 64 * 64);
    attention_core_serial_f32(d.shape, d.qv(), d.kv(), d.vv(), d.mask_ptr(), nullptr, d.cv(serial), split, c.batch,
                              aligned);
    attention_core_serial_f32(d.shape, d.qv(), d.kv(), d.vv(), d.mask_ptr(), nullptr, d.cv(serial), 0, split, aligned);
    CHECK(same_bits(one, serial));
    // The whole batch in one serial call (keys/values shared by every item are then packed once per head).
    std::vector<float> whole = d.ctx;
    attention_core_serial_f32(d.shape, d.qv(), d.kv(), d.vv(), d.mask_ptr(), nullptr, d.cv(whole), 0, c.batch, aligned);
    CHECK(same_bits(one, whole));
  }
  omp_set_num_threads(saved_threads);
}

TEST_CASE("attention core: a batch range outside the shape is an error") {
  CoreData d(kCases[2], 5);
  std::vector<float> out = d.ctx;
  std::vector<float> scratch(size_t(attention_core_scratch_floats(d.shape) + 16));
  CHECK_THROWS_WITH_AS(
      attention_core_serial_f32(d.shape, d.qv(), d.kv(), d.vv(), nullptr, nullptr, d.cv(out), 1, 4, scratch.data()),
      doctest::Contains("batch range [1, 4)"), std::invalid_argument);
}
