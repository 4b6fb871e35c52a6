// The daemon's per-frame path allocates nothing in steady state: a real
// Pipeline on ipc:// sockets, counted with a global operator new. libzmq's
// own message buffers use malloc and are outside what this counts.
// A log line is not per frame: the rate-limited warnings (at most one per
// kind per 5 s) are the one exception, and the measurement is taken where
// none can be written.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <thread>
#include <zmq.hpp>

#include "../support/alloc_counter.h"
#include "fgm.pb.h"
#include "fgmcal/pipeline.h"

namespace fgmcal {
namespace {

namespace fs = std::filesystem;

// REQUIRES: counts cross the DAC threshold under the spedas profile, so the
// DAC state machine, the Bz rule and their counters run on the measured path.
// With `products`, DSL, GSE, GSM and spin fits are on: frames carry a phase
// reference and follow each other in time, so spins complete and are published.
// With `harmonics_missing`, calibration.spin_harmonics is a directory whose one
// table is for another month (no default table): every sample has a phase and
// no table, so each frame is published uncorrected, counted and (rate-limited) logged.
void expect_no_allocation_per_frame(Profile profile, bool products = false, bool harmonics_missing = false) {
  const fs::path dir =
      fs::temp_directory_path() / ("fgmcal_alloc_" + std::to_string(::getpid()) + "_" + profile_name(profile) +
                                   (products ? "_products" : "") + (harmonics_missing ? "_harmonics" : ""));
  fs::create_directories(dir / "cal");
  std::ofstream(dir / "cal" / "tha_fgmcal.txt")
      << "2020-01-01T00:00:00Z 3.61 11.00 5.35 0.08291 -0.0032 -0.99635 -0.00041 -1 0.00116 -0.99654 -0.00292 "
         "-0.08448 3.0\n";
  DaemonConfig cfg;
  cfg.input_endpoint = "ipc://" + (dir / "in").string();
  cfg.input_bind = true;
  cfg.output_endpoint = "ipc://" + (dir / "out").string();
  cfg.cal_dir = (dir / "cal").string();
  cfg.ring_slots = 16;
  cfg.max_samples = 4096;
  cfg.cal = options_for_profile(profile);
  if (products) {
    std::ofstream att(dir / "att.csv");
    att << "time,spinras,spindec\n";
    for (int k = -2; k < 4000; ++k) att << 1700000000LL + 60LL * k << "," << 40 + k / 100.0 << ",63\n";
    cfg.output_dsl = cfg.output_gse = cfg.output_gsm = cfg.output_spin_fits = true;
    cfg.attitude_file = (dir / "att.csv").string();
  }
  if (harmonics_missing) {
    fs::create_directories(dir / "harm");
    std::ofstream(dir / "harm" / "tha_20200101_20200131_avgdist.txt")
        << "0 0.1 0.2 0.3\n180 -0.1 0 0.1\n360 0.1 0.2 0.3\n";
    cfg.spin_harmonics = (dir / "harm").string();
  }
  Pipeline p(cfg);
  ASSERT_TRUE(p.start().is_ok());

  zmq::context_t ctx(1);
  zmq::socket_t sub(ctx, zmq::socket_type::sub);
  sub.set(zmq::sockopt::subscribe, "");
  sub.set(zmq::sockopt::rcvhwm, 100000);
  sub.connect(cfg.output_endpoint);
  zmq::socket_t pub(ctx, zmq::socket_type::pub);
  pub.set(zmq::sockopt::xpub_nodrop, 1);
  pub.connect(cfg.input_endpoint);
  std::this_thread::sleep_for(std::chrono::milliseconds(300));

  // Payloads are serialised up front so this thread allocates nothing while measuring.
  constexpr int kWarm = 200, kMeasured = 2000;
  std::vector<std::string> payloads;
  themis::fgm::v1::RawFrame f;
  double next_start[2] = {1.7e9, 1.7e9};  // per series (products: contiguous in time)
  uint64_t samples = 0;
  for (int i = 0; i < kWarm + kMeasured; ++i) {
    f.Clear();
    f.set_probe("tha");
    f.set_sequence(static_cast<uint64_t>(i));
    f.set_start_time(1.7e9 + i);
    f.set_sample_rate(i % 2 ? 16.0 : 128.0);
    f.set_filter(2);
    f.set_datatype(i % 2 ? themis::fgm::v1::FGL : themis::fgm::v1::FGH);
    const int n = 128 + (i % 7) * 500;  // varying sizes up to 3128
    if (products) {
      f.set_start_time(next_start[i % 2]);
      f.set_sun_pulse_time(1.7e9 - 0.5);
      next_start[i % 2] += n / f.sample_rate();
    }
    if (harmonics_missing) f.set_sun_pulse_time(1.7e9 - 0.5);  // 2023-11: a phase, and no table
    samples += static_cast<uint64_t>(n);
    for (int k = 0; k < n; ++k) {
      // b1 rises through the DAC threshold (132000 counts) and jumps by 1600 above it.
      const int b1 = 131000 + (k % 400) * 10;
      f.add_b1(b1 >= 132000 ? b1 + 1600 : b1);
      f.add_b2(-k);
      f.add_b3(2 * k);
    }
    payloads.push_back(f.SerializeAsString());
  }
  // Counts SSL frames (topics without a '/'); the products' messages are received and not counted.
  bool topic_is_ssl = true, first_part = true;
  auto take = [&](zmq::message_t& m) {
    if (first_part) topic_is_ssl = std::string_view(m.data<char>(), m.size()).find('/') == std::string_view::npos;
    first_part = !m.more();
    return !m.more() && topic_is_ssl ? 1 : 0;
  };
  auto send_recv = [&](int from, int to) {
    zmq::message_t m;
    int got = 0;
    for (int i = from; i < to; ++i) {
      while (!pub.send(zmq::buffer("tha", 3), zmq::send_flags::sndmore | zmq::send_flags::dontwait)) {
        std::this_thread::yield();
      }
      pub.send(zmq::buffer(payloads[static_cast<size_t>(i)]), zmq::send_flags::none);
      while (sub.recv(m, zmq::recv_flags::dontwait)) got += take(m);
    }
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
    while (got < to - from && std::chrono::steady_clock::now() < deadline) {
      if (sub.recv(m, zmq::recv_flags::dontwait))
        got += take(m);
      else
        std::this_thread::sleep_for(std::chrono::microseconds(100));
    }
    return got;
  };
  // The first warm-up frame's warnings are logged (each kind once); the next
  // could be 5 s later (RateLimitedLog), which bounds what is measured exactly.
  const auto warm_start = std::chrono::steady_clock::now();
  ASSERT_EQ(send_recv(0, kWarm), kWarm);
  const long before = test::allocation_count();
  const int got = send_recv(kWarm, kWarm + kMeasured);
  const long allocs = test::allocation_count() - before;
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - warm_start).count();
  EXPECT_EQ(got, kMeasured);
  if (seconds < 4.9) {
    EXPECT_EQ(allocs, 0) << allocs << " operator new calls for " << kMeasured << " frames";
  } else {  // (a slow machine) a rate-limited line a kind per 5 s may have been written: a few calls each
    EXPECT_LE(allocs, 64 * static_cast<long>(seconds / 5.0))
        << allocs << " operator new calls for " << kMeasured << " frames in " << seconds << " s";
  }
  p.request_stop();
  p.wait();
  EXPECT_EQ(p.counters().frames_out.load(), static_cast<uint64_t>(kWarm + kMeasured));
  if (profile == Profile::kSpedas) {
    EXPECT_GT(p.counters().dac_jumps[0].load(), 1000u);
  }
  if (products) {
    EXPECT_EQ(p.counters().gse_frames_out_per_probe[0].load(), static_cast<uint64_t>(kWarm + kMeasured));
    EXPECT_GT(p.counters().spin_fits_out_per_probe[0].load(), 1000u);
  }
  if (harmonics_missing) {  // every sample reached the table lookup and found none
    EXPECT_EQ(p.counters().harmonics_no_table.load(), samples);
    EXPECT_EQ(p.counters().harmonics_corrected[0].load(), 0u);
    EXPECT_EQ(p.counters().harmonics_no_phase.load(), 0u);
  }
  fs::remove_all(dir);
}

TEST(PipelineAlloc, NoAllocationPerFrameInSteadyState) {
  expect_no_allocation_per_frame(Profile::kSeed);
}

TEST(PipelineAlloc, NoAllocationPerFrameUnderTheSpedasProfile) {
  expect_no_allocation_per_frame(Profile::kSpedas);
}

TEST(PipelineAlloc, NoAllocationPerFrameWithEveryProduct) {
  expect_no_allocation_per_frame(Profile::kSpedas, true);
}

// A month without a spin-harmonic table costs a lookup a sample: no message is
// built per sample (SpinHarmonicSource remembers the miss) nor per frame (the
// worker's warning is built only when the rate limiter lets it through).
TEST(PipelineAlloc, NoAllocationPerFrameInAMonthWithoutASpinHarmonicTable) {
  expect_no_allocation_per_frame(Profile::kSpedas, false, true);
}

}  // namespace
}  // namespace fgmcal
