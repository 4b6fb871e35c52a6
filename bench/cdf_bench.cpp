// The CDF reader against memcpy of the same bytes (issue 23 item 7: "the
// reader at memory speed on uncompressed variables"): one [3] CDF_DOUBLE
// variable of 4 M records (96 MiB) written by CdfWriter, then read whole,
// little-endian (the host's: a copy) and GZIP-compressed; memcpy of the same
// size is the floor. Bytes/s in the table; compare within one run.
#include <benchmark/benchmark.h>
#include <unistd.h>

#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include "fgmcal/cdf.h"
#include "fgmcal/cdf_writer.h"

namespace {

constexpr size_t kRecords = size_t{4} << 20;

const fgmcal::cdf::CdfFile& file(int gzip) {
  static std::vector<std::unique_ptr<fgmcal::cdf::CdfFile>> files(10);
  auto& f = files[static_cast<size_t>(gzip)];
  if (f) return *f;
  const std::string path = "/tmp/fgmcal_cdf_bench_" + std::to_string(getpid()) + "_" + std::to_string(gzip) + ".cdf";
  auto w = fgmcal::cdf::CdfWriter::create(path, {gzip});
  const int b = w.value()->add_variable("B", fgmcal::cdf::Type::kDouble, {3});
  std::vector<double> v(3 * 65536);
  for (size_t at = 0; at < kRecords; at += 65536) {
    for (size_t i = 0; i < v.size(); ++i) v[i] = static_cast<double>((at * 3 + i) % 100003) * 0.25 - 5000.0;
    (void)w.value()->append(b, v.data(), 65536);
  }
  (void)w.value()->close();
  auto r = fgmcal::cdf::CdfFile::open(path);
  std::remove(path.c_str());
  f = std::make_unique<fgmcal::cdf::CdfFile>(std::move(r.value()));
  return *f;
}

void BM_Memcpy(benchmark::State& state) {
  std::vector<uint8_t> a(kRecords * 24, 1), b(kRecords * 24);
  for (auto _ : state) {
    std::memcpy(b.data(), a.data(), a.size());
    benchmark::DoNotOptimize(b.data());
  }
  state.SetBytesProcessed(static_cast<int64_t>(state.iterations()) * static_cast<int64_t>(a.size()));
}

// The same copy into a buffer allocated each time, as a reader's result is
// (its pages fault in on first touch: most of the cost in this VM).
void BM_MemcpyFresh(benchmark::State& state) {
  std::vector<uint8_t> a(kRecords * 24, 1);
  for (auto _ : state) {
    std::unique_ptr<uint8_t[]> b(new uint8_t[a.size()]);
    std::memcpy(b.get(), a.data(), a.size());
    benchmark::DoNotOptimize(b.get());
  }
  state.SetBytesProcessed(static_cast<int64_t>(state.iterations()) * static_cast<int64_t>(a.size()));
}

void BM_CdfRead(benchmark::State& state) {
  const auto& f = file(static_cast<int>(state.range(0)));
  const auto* v = f.find("B");
  for (auto _ : state) {
    auto r = f.read(*v);
    benchmark::DoNotOptimize(r.value().bytes.data());
  }
  state.SetBytesProcessed(static_cast<int64_t>(state.iterations()) * static_cast<int64_t>(kRecords * 24));
}

}  // namespace

BENCHMARK(BM_Memcpy)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_MemcpyFresh)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_CdfRead)->Arg(0)->Arg(1)->ArgName("gzip")->Unit(benchmark::kMillisecond);
BENCHMARK_MAIN();
