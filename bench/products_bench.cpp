// The products' computation per sample, as the daemon runs it on a frame
// (frame_products.h): the despin (one pulse; the spin model's phase a
// sample), GSE and GSM (one GeoInterpolator kept from frame to frame), the
// spin fitter; and, for scale, libm's sin and cos a sample (the despin before
// issue 37) and one exact geometry (geo_transform). items_per_second =
// samples/s. Run: build/release/bench/fgmcal_products_bench
#include <benchmark/benchmark.h>

#include <cmath>
#include <vector>

#include "fgm.pb.h"
#include "fgmcal/frame_products.h"

namespace {

namespace pb = themis::fgm::v1;
using fgmcal::Attitude;
using fgmcal::FramePhases;
using fgmcal::PhaseReference;

constexpr double kT0 = 1.7e9, kRate = 128.0;

pb::SslFrame frame(double start, int n, pb::Coordinates c) {
  pb::SslFrame f;
  f.set_start_time(start);
  f.set_sample_rate(kRate);
  f.set_coordinates(c);
  for (int i = 0; i < n; ++i) {
    f.add_bx(100.0 * std::cos(0.1 * i));
    f.add_by(100.0 * std::sin(0.1 * i));
    f.add_bz(20.0);
  }
  return f;
}

// The attitude of bench/run_e2e.py --products: a row a minute.
Attitude attitude() {
  std::vector<Attitude::Row> rows;
  for (int k = 0; k < 200000; k += 60) rows.push_back({kT0 - 60 + k, 40 + k * 1e-5, 63 - k * 1e-6});
  return Attitude::from_rows(rows, "bench").value();
}

void BM_DespinPulse(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  pb::SslFrame ssl = frame(kT0, n, pb::SSL), dsl;
  const PhaseReference ref = PhaseReference::from_pulse(kT0 - 1.3, 3.0);
  for (auto _ : state) {
    fgmcal::despin_frame(ssl, FramePhases{&ref, 1}, &dsl);
    benchmark::DoNotOptimize(dsl.bx().data());
  }
  state.SetItemsProcessed(state.iterations() * n);
}
BENCHMARK(BM_DespinPulse)->Arg(128)->Arg(1024);

void BM_DespinSpinModel(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  pb::SslFrame ssl = frame(kT0, n, pb::SSL), dsl;
  std::vector<PhaseReference> refs;
  for (int i = 0; i < n; ++i) refs.push_back(PhaseReference::from_model(kT0 - 1.3, 3.0, std::fmod(i * 0.94, 360.0)));
  for (auto _ : state) {
    fgmcal::despin_frame(ssl, FramePhases{refs.data(), refs.size()}, &dsl);
    benchmark::DoNotOptimize(dsl.bx().data());
  }
  state.SetItemsProcessed(state.iterations() * n);
}
BENCHMARK(BM_DespinSpinModel)->Arg(1024);

void BM_LibmSinCos(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  std::vector<double> x(static_cast<size_t>(n)), y(static_cast<size_t>(n));
  const double w = 2.0 * 3.141592653589793 / 3.0;
  for (auto _ : state) {
    for (int i = 0; i < n; ++i) {
      const double phi = w * (kT0 + i / kRate - (kT0 - 1.3));
      x[static_cast<size_t>(i)] = std::cos(phi);
      y[static_cast<size_t>(i)] = std::sin(phi);
    }
    benchmark::DoNotOptimize(x.data());
    benchmark::DoNotOptimize(y.data());
  }
  state.SetItemsProcessed(state.iterations() * n);
}
BENCHMARK(BM_LibmSinCos)->Arg(1024);

void BM_GeoFrames(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  const Attitude att = attitude();
  fgmcal::GeoInterpolator geo;
  pb::SslFrame dsl = frame(kT0, n, pb::DSL), gse, gsm;
  double start = kT0;
  for (auto _ : state) {
    dsl.set_start_time(start);  // the frames move through the day: a new piece every 64 s or attitude row
    fgmcal::geo_frames(dsl, att, geo, &gse, &gsm);
    benchmark::DoNotOptimize(gsm.bx().data());
    start += n / kRate;
    if (start > kT0 + 190000) start = kT0;
  }
  state.SetItemsProcessed(state.iterations() * n);
}
BENCHMARK(BM_GeoFrames)->Arg(128)->Arg(1024);

void BM_GeoTransformExact(benchmark::State& state) {
  const Attitude att = attitude();
  double t = kT0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(fgmcal::geo_transform(att, t));
    t += 0.125;
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_GeoTransformExact);

void BM_SpinFitter(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  fgmcal::SpinFitter fitter(1024);  // a 3 s spin at 128 Hz: 384 samples
  const PhaseReference ref = PhaseReference::from_pulse(kT0 - 1.3, 3.0);
  // x a sine at the spin (a field of 100 nT in the spin plane): every spin fits in one pass. 8 s
  // frames are 8/3 spins: the samples of 3 frames, repeated (start moves on by 24 s).
  std::vector<double> x(3 * static_cast<size_t>(n));
  for (size_t i = 0; i < x.size(); ++i) x[i] = 100.0 * std::cos(ref.radians(kT0 + i / kRate) + 0.3);
  double start = kT0;
  size_t fits = 0, k = 0;
  for (auto _ : state) {
    const double* xs = &x[(k++ % 3) * static_cast<size_t>(n)];
    for (int i = 0; i < n; ++i)
      fitter.push(start + i / kRate, xs[i], 20.0, ref, [&](const fgmcal::SpinFit&) { ++fits; });
    start += n / kRate;
  }
  benchmark::DoNotOptimize(fits);
  state.SetItemsProcessed(state.iterations() * n);
}
BENCHMARK(BM_SpinFitter)->Arg(1024);

}  // namespace

BENCHMARK_MAIN();
