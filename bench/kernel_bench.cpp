// Kernel throughput: scalar oracle vs SIMD apply, and the full Calibrator
// (record selection + cached fold + kernel) at 128, 4096 and 1M samples.
// items_per_second = samples/s. Run: build/release/bench/fgmcal_kernel_bench
#include <benchmark/benchmark.h>

#include <cmath>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include "fgmcal/calibrator.h"
#include "fgmcal/dac_correction.h"
#include "kernel.h"  // src/core (core-private)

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

// Counts of a ~3500 nT spinning field crossing the DAC threshold twice a
// spin (with the hardware's jump), so every branch of the DAC step runs.
// amplitude 50 nT: a typical field away from perigee (never near the threshold).
struct PerigeeData : Data {
  explicit PerigeeData(size_t n, double amplitude_counts = 1.17e6) : Data(n), r1(n), r2(n), r3(n) {
    for (size_t i = 0; i < n; ++i) {
      const double t = static_cast<double>(i) / 128.0;
      for (int c = 0; c < 3; ++c) {
        const double v = amplitude_counts * std::sin(2 * M_PI * t / 3.0 + c) + 1000.0 * c;
        const int32_t b = static_cast<int32_t>(v + (v >= 132000 ? 1600 : 0));
        (c == 0 ? r1 : c == 1 ? r2 : r3)[i] = b;
      }
    }
  }
  void reload() {
    std::memcpy(b1.data(), r1.data(), r1.size() * 4);
    std::memcpy(b2.data(), r2.data(), r2.size() * 4);
    std::memcpy(b3.data(), r3.data(), r3.size() * 4);
  }
  std::vector<int32_t> r1, r2, r3;
};

// The per-frame work of the daemon's worker without the transport: the
// frame's counts (copied in, as from a message), the DAC correction when
// range(1) != 0, the Calibrator. Seed and spedas differ only by the DAC step.
void BM_FramePath(benchmark::State& st) {
  const size_t n = static_cast<size_t>(st.range(0));
  const bool dac = st.range(1) != 0;
  const fgmcal::DataType type = st.range(2) == 0 ? fgmcal::DataType::kFgl : fgmcal::DataType::kFgh;
  const bool quiet = st.range(3) != 0;
  PerigeeData d(n, quiet ? 50.0 / fgmcal::kFixedKr : 1.17e6);
  fgmcal::CalRecord r;
  r.time = 0;
  r.spin_period = 3;
  const fgmcal::CalFile cal = fgmcal::CalFile::from_records({r}, "bench");
  fgmcal::Calibrator c;
  fgmcal::DacState state;
  fgmcal::SampleParams p;
  p.type = type;
  p.rate_hz = type == fgmcal::DataType::kFgl ? 16 : 128;
  p.filter = 2;
  for (auto _ : st) {
    d.reload();
    if (dac) state.correct_frame(2, type, p.rate_hz, d.b1, d.b2, d.b3);
    c.apply(cal, 1, p, fgmcal::TimeAxis{1e9, p.rate_hz, {}}, d.in(), d.out());
    benchmark::ClobberMemory();
  }
  st.SetItemsProcessed(st.iterations() * st.range(0));
  st.SetLabel(std::string(dac ? "with DAC " : "no DAC ") + fgmcal::data_type_name(type) +
              (quiet ? " 50 nT field" : " 3500 nT perigee field"));
}

// The DAC step alone (three components).
void BM_DacOnly(benchmark::State& st) {
  const size_t n = static_cast<size_t>(st.range(0));
  const fgmcal::DataType type = st.range(1) == 0 ? fgmcal::DataType::kFgl : fgmcal::DataType::kFgh;
  PerigeeData d(n);
  fgmcal::DacState state;
  for (auto _ : st) {
    d.reload();
    state.correct_frame(2, type, type == fgmcal::DataType::kFgl ? 16 : 128, d.b1, d.b2, d.b3);
    benchmark::ClobberMemory();
  }
  st.SetItemsProcessed(st.iterations() * st.range(0));
  st.SetLabel(fgmcal::data_type_name(type));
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
BENCHMARK(BM_FramePath)
    ->Args({4096, 0, 0, 0})
    ->Args({4096, 1, 0, 0})
    ->Args({4096, 0, 1, 0})
    ->Args({4096, 1, 1, 0})
    ->Args({4096, 0, 0, 1})
    ->Args({4096, 1, 0, 1})
    ->Args({4096, 0, 1, 1})
    ->Args({4096, 1, 1, 1});
BENCHMARK(BM_DacOnly)->Args({4096, 0})->Args({4096, 1});
BENCHMARK_MAIN();
