// Kernel throughput: scalar oracle vs SIMD apply, and the full Calibrator
// (record selection + cached fold + kernel) at 128, 4096 and 1M samples.
// items_per_second = samples/s. Run: build/release/bench/fgmcal_kernel_bench
#include <benchmark/benchmark.h>

#include <cstring>
#include <random>
#include <vector>

#include "fgmcal/calibrator.h"
#include "fgmcal/kernel.h"

namespace {

struct Data {
  explicit Data(size_t n) : b1(n), b2(n), b3(n), x(n), y(n), z(n) {
    std::mt19937 rng(3);
    std::uniform_int_distribution<int32_t> c(-8000000, 8000000);
    for (size_t i = 0; i < n; ++i) b1[i] = c(rng), b2[i] = c(rng), b3[i] = c(rng);
    // Touch the outputs once so first-touch page faults are not measured.
    std::memset(x.data(), 0, n * 8), std::memset(y.data(), 0, n * 8), std::memset(z.data(), 0, n * 8);
  }
  std::vector<int32_t> b1, b2, b3;
  std::vector<double> x, y, z;
  fgmcal::CountsView in() const { return {b1, b2, b3}; }
  fgmcal::SslView out() { return {x, y, z}; }
};

fgmcal::Affine3 affine() {
  fgmcal::Affine3 f{};
  for (int i = 0; i < 9; ++i) f.m[i] = 1e-3 * (i + 1);
  f.o[0] = 1, f.o[1] = 2, f.o[2] = 3;
  return f;
}

void BM_Scalar(benchmark::State& st) {
  Data d(static_cast<size_t>(st.range(0)));
  const fgmcal::Affine3 f = affine();
  for (auto _ : st) {
    fgmcal::apply_affine_scalar(f, d.in(), d.out());
    benchmark::ClobberMemory();
  }
  st.SetItemsProcessed(st.iterations() * st.range(0));
  st.SetBytesProcessed(st.iterations() * st.range(0) * 36);
}

void BM_Simd(benchmark::State& st) {
  Data d(static_cast<size_t>(st.range(0)));
  const fgmcal::Affine3 f = affine();
  for (auto _ : st) {
    fgmcal::apply_affine(f, d.in(), d.out());
    benchmark::ClobberMemory();
  }
  st.SetItemsProcessed(st.iterations() * st.range(0));
  st.SetBytesProcessed(st.iterations() * st.range(0) * 36);
}

void BM_Calibrator(benchmark::State& st) {
  const size_t n = static_cast<size_t>(st.range(0));
  Data d(n);
  fgmcal::CalRecord r;
  r.time = 0;
  r.spin_period = 3;
  const fgmcal::CalFile cal = fgmcal::CalFile::from_records({r}, "bench");
  fgmcal::Calibrator c;
  fgmcal::SampleParams p;
  p.rate_hz = 16;
  p.filter = 2;
  for (auto _ : st) {
    c.apply(cal, 1, p, fgmcal::TimeAxis{1e9, 16, {}}, d.in(), d.out());
    benchmark::ClobberMemory();
  }
  st.SetItemsProcessed(st.iterations() * st.range(0));
}

// Streaming reference on the same buffers: read 12 B, write 24 B per sample.
void BM_CopyReference(benchmark::State& st) {
  const size_t n = static_cast<size_t>(st.range(0));
  Data d(n);
  for (auto _ : st) {
    for (size_t i = 0; i < n; ++i) {
      d.x[i] = d.b1[i];
      d.y[i] = d.b2[i];
      d.z[i] = d.b3[i];
    }
    benchmark::ClobberMemory();
  }
  st.SetItemsProcessed(st.iterations() * st.range(0));
}

}  // namespace

BENCHMARK(BM_Scalar)->Arg(128)->Arg(4096)->Arg(1 << 20);
BENCHMARK(BM_Simd)->Arg(128)->Arg(4096)->Arg(1 << 20);
BENCHMARK(BM_Calibrator)->Arg(128)->Arg(4096)->Arg(1 << 20);
BENCHMARK(BM_CopyReference)->Arg(4096)->Arg(1 << 20);
BENCHMARK_MAIN();
