// benchmarks/cases/gemm.cpp — GEMM at the release velocity network's shapes (rows 256 = 2 persons ×
// 128 frames, y = x·Wᵀ with W stored (out, in)) and a square 2048³ for reference, each against
// OpenBLAS sgemm (in a child process without OPENBLAS_CORETYPE / OPENBLAS_L2_SIZE, so that it
// picks its best kernel for this CPU) and Eigen on the same data. Also `tiles_*`: every micro-kernel
// tile shape of every supported ISA on the model shapes, the measurement behind the default tiles;
// `prepacked_*`: the same layers with W packed once (the velocity network's path); `strassen_*`: the
// network's one-person products by one-level Strassen against Classic on cold weights; `micro_*`: the
// default micro-kernel alone on cache-resident panels.
#include <algorithm>
#include <memory>
#include <random>
#include <string>
#include <vector>

#ifdef STACOM_HAVE_OPENBLAS
#include <cblas.h>
#endif

#include "benchmarks/eigen_peer.h"
#include "benchmarks/harness.h"
#include "kernels/cpu.h"
#include "kernels/gemm.h"
#include "kernels/gemm/gemm_internal.h"
#include "kernels/gemm/gemm_prepacked.h"
#include "kernels/tensor.h"

namespace {

using namespace stacom;
using namespace stacom::bench;

struct GemmShape {
  int64_t M, N, K;
  Trans tb;  // Trans::Yes: a linear layer, B = W stored (N, K); Trans::No: plain row-major (K, N)
  const char* what;
};

// The inputs of one case: x (M, K), W (N, K) or B (K, N), y (M, N); filled once, reused by every rep.
struct GemmData {
  GemmShape shape;
  std::vector<float> a, b, c;
  explicit GemmData(const GemmShape& s) : shape(s), a(size_t(s.M * s.K)), b(size_t(s.K * s.N)), c(size_t(s.M * s.N)) {
    std::mt19937 rng(42);
    std::uniform_real_distribution<float> u(-1.f, 1.f);
    for (float& v : a) v = u(rng);
    for (float& v : b) v = u(rng);
  }
  int64_t ldb() const { return shape.tb == Trans::Yes ? shape.K : shape.N; }
};

const GemmShape kShapes[] = {
    {256, 512, 512, Trans::Yes, "y = x·Wᵀ, x (256, 512), W (512, 512): attention projections"},
    {256, 1024, 512, Trans::Yes, "y = x·Wᵀ, x (256, 512), W (1024, 512): MLP up"},
    {256, 512, 1024, Trans::Yes, "y = x·Wᵀ, x (256, 1024), W (512, 1024): MLP down"},
    {256, 1536, 512, Trans::Yes, "y = x·Wᵀ, x (256, 512), W (1536, 512): packed q,k,v in-projection"},
    {2048, 2048, 2048, Trans::No, "C = A·B, square 2048³ row-major, for reference"},
};

std::string shape_name(const GemmShape& s) {
  return std::to_string(s.M) + "x" + std::to_string(s.N) + "x" + std::to_string(s.K);
}

Peer openblas_peer(const GemmShape& s) {
  Peer p;
  p.name = "openblas";
#ifdef STACOM_HAVE_OPENBLAS
  p.unset_env = {"OPENBLAS_CORETYPE", "OPENBLAS_L2_SIZE"};
  p.setup = [s](const Context& ctx) {
    openblas_set_num_threads(ctx.threads);
    auto d = std::make_shared<GemmData>(s);
    return Work([d] {
      const GemmShape& g = d->shape;
      cblas_sgemm(CblasRowMajor, CblasNoTrans, g.tb == Trans::Yes ? CblasTrans : CblasNoTrans, int(g.M), int(g.N),
                  int(g.K), 1.f, d->a.data(), int(g.K), d->b.data(), int(d->ldb()), 0.f, d->c.data(), int(g.N));
      do_not_optimise(d->c.data());
    });
  };
  p.kernel = [] { return std::string(openblas_get_corename()); };
#else
  p.setup = [](const Context&) -> Work { throw std::runtime_error("built without OpenBLAS (pkg-config openblas)"); };
#endif
  return p;
}

Peer eigen_peer(const GemmShape& s) {
  Peer p;
  p.name = "eigen";
  p.setup = [s](const Context& ctx) {
    require_eigen_peer();
    eigen_peer_set_threads(ctx.threads);
    auto d = std::make_shared<GemmData>(s);
    return Work([d] {
      const GemmShape& g = d->shape;
      eigen_peer_gemm(g.tb == Trans::Yes, g.M, g.N, g.K, d->a.data(), d->b.data(), d->c.data());
      do_not_optimise(d->c.data());
    });
  };
  p.kernel = eigen_peer_kernel;
  return p;
}

}  // namespace

STACOM_BENCH_CASES(gemm) {
  std::vector<Case> cases;
  for (const GemmShape& s : kShapes) {
    Case c;
    c.name = "gemm_" + shape_name(s);
    c.description = s.what;
    c.flops = 2.0 * double(s.M) * double(s.N) * double(s.K);
    c.setup = [s](const Context&) {
      auto d = std::make_shared<GemmData>(s);
      return Work([d] {
        const GemmShape& g = d->shape;
        gemm_f32(Trans::No, g.tb, g.M, g.N, g.K, 1.f, d->a.data(), g.K, d->b.data(), d->ldb(), 0.f, d->c.data(), g.N);
        do_not_optimise(d->c.data());
      });
    };
    c.kernel = [] { return std::string(gemm_f32_kernel_name()); };
    c.peers = {openblas_peer(s), eigen_peer(s)};
    cases.push_back(std::move(c));
  }
  return cases;
}

// tiles_<kernel>_<shape>: one tile shape through the packed driver, no peers.
STACOM_BENCH_CASES(gemm_tiles) {
  std::vector<Case> cases;
  std::vector<const gemm_detail::GemmKernel*> kernels;
  for (const auto& k : gemm_detail::gemm_kernel_variants_generic()) kernels.push_back(&k);
  if (isa_supported(Isa::Avx2))
    for (const auto& k : gemm_detail::gemm_kernel_variants_avx2()) kernels.push_back(&k);
  if (isa_supported(Isa::Avx512))
    for (const auto& k : gemm_detail::gemm_kernel_variants_avx512()) kernels.push_back(&k);
  for (const gemm_detail::GemmKernel* k : kernels) {
    for (const GemmShape& s : kShapes) {
      if (s.M == 2048) continue;
      Case c;
      c.name = std::string("tiles_") + (k->name + std::string("gemm_f32_").size()) + "_" + shape_name(s);
      c.description = std::string(k->name) + " on " + s.what;
      c.flops = 2.0 * double(s.M) * double(s.N) * double(s.K);
      c.setup = [s, k](const Context&) {
        auto d = std::make_shared<GemmData>(s);
        return Work([d, k] {
          const GemmShape& g = d->shape;
          gemm_detail::gemm_packed(*k, Trans::No, g.tb, g.M, g.N, g.K, 1.f, d->a.data(), g.K, d->b.data(), d->ldb(),
                                   0.f, d->c.data(), g.N);
          do_not_optimise(d->c.data());
        });
      };
      const std::string name = k->name;
      c.kernel = [name] { return name; };
      cases.push_back(std::move(c));
    }
  }
  return cases;
}

// prepacked_<shape>: the same linear layers with W packed once in setup (gemm_f32_prepacked, as the
// velocity network runs them), plus the bias in the epilogue; compare with gemm_<shape> for the cost of
// packing W on every call. Also the 128-row (one person) shapes the network runs (its AdaLN modulations
// are six of the 128×1024×512 per block), and the six of a block stacked into one 6144-wide weight
// (the layout the network used before: measured against six separate products, which it runs now).
STACOM_BENCH_CASES(gemm_prepacked) {
  std::vector<Case> cases;
  std::vector<GemmShape> shapes;
  for (const GemmShape& s : kShapes)
    if (s.tb == Trans::Yes) {
      shapes.push_back(s);
      shapes.push_back({128, s.N, s.K, Trans::Yes, "one person's rows"});
    }
  shapes.push_back({128, 6144, 512, Trans::Yes, "one block's six AdaLN modulations stacked into one weight"});
  for (const GemmShape& s : shapes) {
    Case c;
    c.name = "prepacked_" + shape_name(s);
    c.description = std::string("W packed once, bias in the epilogue: ") + s.what;
    c.flops = 2.0 * double(s.M) * double(s.N) * double(s.K);
    c.setup = [s](const Context&) {
      auto d = std::make_shared<GemmData>(s);
      auto w = std::make_shared<PrepackedB>(PrepackedB::linear_weight(d->b.data(), s.N, s.K));
      auto bias = std::make_shared<std::vector<float>>(size_t(s.N), 0.25f);
      return Work([d, w, bias] {
        const GemmShape& g = d->shape;
        gemm_f32_prepacked(g.M, g.K, d->a.data(), g.K, *w, 0.f, d->c.data(), g.N, bias->data());
        do_not_optimise(d->c.data());
      });
    };
    c.kernel = [s] { return std::string(PrepackedB::kernel_name_for(active_isa(), s.N)); };
    cases.push_back(std::move(c));
  }
  return cases;
}

// strassen_<shape>: the network's 128-row products with W packed for one-level Strassen
// (GemmAlgorithm::Strassen, kernels/gemm/gemm_strassen.cpp), against the same weights packed Classic as
// the peer `classic`. Both walk a ring of distinct weights of 64 MiB in all (packed: 64 MiB Classic,
// 112 MiB Strassen), at least twice the last-level cache of the development machine, so that every
// product finds its weight cold, as in the forward (whose weights, 236 MB, are read once per forward).
struct WeightRing {
  std::shared_ptr<GemmData> data;
  std::vector<PrepackedB> packed;
  size_t next = 0;
};

std::shared_ptr<WeightRing> weight_ring(const GemmShape& s, GemmAlgorithm algorithm) {
  auto ring = std::make_shared<WeightRing>();
  ring->data = std::make_shared<GemmData>(s);
  const int64_t copies = std::max<int64_t>(2, (int64_t(64) << 20) / (s.N * s.K * int64_t(sizeof(float))));
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(-1.f, 1.f);
  std::vector<float> w(size_t(s.N * s.K));
  for (int64_t c = 0; c < copies; ++c) {
    for (float& v : w) v = u(rng);
    ring->packed.push_back(PrepackedB::linear_weight(w.data(), s.N, s.K, algorithm));
  }
  return ring;
}

Work ring_work(std::shared_ptr<WeightRing> ring) {
  return Work([ring] {
    const GemmShape& g = ring->data->shape;
    const PrepackedB& w = ring->packed[ring->next];
    ring->next = (ring->next + 1) % ring->packed.size();
    gemm_f32_prepacked(g.M, g.K, ring->data->a.data(), g.K, w, 0.f, ring->data->c.data(), g.N);
    do_not_optimise(ring->data->c.data());
  });
}

STACOM_BENCH_CASES(gemm_strassen) {
  std::vector<Case> cases;
  const GemmShape shapes[] = {
      {128, 1536, 512, Trans::Yes, "sa q,k,v in-projection"},
      {128, 1024, 512, Trans::Yes, "AdaLN modulation, CA/OCA k,v, FFN up"},
      {128, 512, 1024, Trans::Yes, "FFN down"},
      {128, 512, 512, Trans::Yes, "out-projections, CA/OCA q"},
  };
  for (const GemmShape& s : shapes) {
    Case c;
    c.name = "strassen_" + shape_name(s);
    c.description = std::string("one-level Strassen on cold prepacked weights, one person's rows: ") + s.what;
    c.flops = 2.0 * double(s.M) * double(s.N) * double(s.K);  // the classic count, for a comparable rate
    c.setup = [s](const Context&) { return ring_work(weight_ring(s, GemmAlgorithm::Strassen)); };
    c.kernel = [s] { return std::string(PrepackedB::kernel_name_for(active_isa(), s.N, GemmAlgorithm::Strassen)); };
    Peer classic;
    classic.name = "classic";
    classic.setup = [s](const Context&) { return ring_work(weight_ring(s, GemmAlgorithm::Classic)); };
    classic.kernel = [s] { return std::string(PrepackedB::kernel_name_for(active_isa(), s.N)); };
    c.peers.push_back(std::move(classic));
    cases.push_back(std::move(c));
  }
  return cases;
}

// micro_<kernel>: the default micro-kernel alone on one packed A panel and one packed B panel that stay
// in L1/L2 (kc = the kernel's kc), 64 tiles a repetition: the ceiling any driver can reach with it.
STACOM_BENCH_CASE(gemm_micro) {
  const gemm_detail::GemmKernel& k = gemm_detail::gemm_kernel_for(active_isa());
  Case c;
  c.name = std::string("micro_") + (k.name + std::string("gemm_f32_").size());
  c.description = std::string(k.name) + " micro-kernel on cache-resident panels (kc = its kc), 64 tiles";
  c.flops = 64.0 * 2.0 * k.mr * k.nr * k.kc;
  c.setup = [&k](const Context&) {
    struct Panels {
      Tensor ap, bp, c;
    };
    auto p = std::make_shared<Panels>();
    p->ap = Tensor({int64_t(k.kc) * k.mr});  // ap: (kc, MR)
    p->bp = Tensor({int64_t(k.kc) * k.nr});  // bp: (kc, NR)
    p->c = Tensor({int64_t(k.mr), int64_t(k.nr)});
    for (int64_t i = 0; i < p->ap.numel(); ++i) p->ap.data()[i] = 1e-3f * float(i % 97);
    for (int64_t i = 0; i < p->bp.numel(); ++i) p->bp.data()[i] = 1e-3f * float(i % 89);
    return Work([p, &k] {
      for (int r = 0; r < 64; ++r)
        k.micro(k.kc, p->ap.data(), p->bp.data(), p->c.data(), k.nr, k.mr, k.nr, 1.f, r == 0 ? 0.f : 1.f, nullptr,
                nullptr);
      do_not_optimise(p->c.data());
    });
  };
  c.kernel = [&k] { return std::string(k.name); };
  return c;
}
