// The DAC correction against hand-worked series (MISSION_PROCESSING.md
// section 2; every expected number below was worked out by hand from the
// formulas there, the arithmetic shown), and the streaming contract of
// DacSeries / DacState against a plain whole-series loop.
#include "fgmcal/dac_correction.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <random>
#include <sstream>
#include <vector>

namespace fgmcal {
namespace {

// tha b1: T = 132000, J = 1600, S = 1.25 (the table's first line).
const DacParams kB1{132000, 1600, 1.25};

// --- Streaming ---------------------------------------------------------------
// The mission's loop over a whole series, written out plainly.
std::vector<int32_t> whole_series(DataType type, const DacParams& p, double f, const std::vector<int32_t>& b) {
  const size_t n = b.size();
  std::vector<int32_t> s(n, 0);
  int32_t corr = 0;
  for (size_t i = 2; i + 2 <= n; ++i) {  // i = 2 .. n-2
    corr = dac_step(type, p, f, corr, b[i - 2], b[i - 1], b[i], b[i + 1]);
    s[i] = corr;
  }
  return s;
}

TEST(DacTable, BuiltInHoldsTheMissionTablesAsPrinted) {
  const DacTable& t = DacTable::builtin();
  // Spot checks against MISSION_PROCESSING.md section 2, one per column and row.
  EXPECT_EQ(t.at(0, 0).threshold, 132000);
  EXPECT_EQ(t.at(0, 1).threshold, 132675);
  EXPECT_EQ(t.at(3, 2).threshold, 131950);
  EXPECT_EQ(t.at(4, 2).threshold, 131625);
  EXPECT_EQ(t.at(1, 1).jump, 1420);
  EXPECT_EQ(t.at(1, 2).jump, 1280);
  EXPECT_EQ(t.at(4, 1).jump, 1727);
  EXPECT_DOUBLE_EQ(t.at(1, 2).slope, 1.305);
  EXPECT_DOUBLE_EQ(t.at(2, 1).slope, 1.255);
  EXPECT_DOUBLE_EQ(t.at(3, 1).slope, 1.242);
  EXPECT_DOUBLE_EQ(t.at(4, 0).slope, 1.250);
}

TEST(DacTable, ShippedFileParsesAndEqualsTheBuiltIn) {
  auto f = DacTable::load(std::string(FGMCAL_SOURCE_DIR) + "/deploy/dac/thm_fgm_dac_corrections.txt");
  ASSERT_TRUE(f.is_ok()) << f.status().message();
  for (size_t p = 0; p < kNumProbes; ++p)
    for (size_t c = 0; c < 3; ++c) {
      EXPECT_EQ(f.value().at(p, c).threshold, DacTable::builtin().at(p, c).threshold);
      EXPECT_EQ(f.value().at(p, c).jump, DacTable::builtin().at(p, c).jump);
      EXPECT_EQ(f.value().at(p, c).slope, DacTable::builtin().at(p, c).slope);
    }
}

TEST(DacTable, BadFilesAreRefusedWithFileAndLine) {
  std::string good;
  for (const char* p : kProbeNames)
    for (const char* c : {"b1", "b2", "b3"}) good += std::string(p) + " " + c + " 132000 1600 1.25\n";
  ASSERT_TRUE(DacTable::parse(good, "t").is_ok());
  auto msg = [](const std::string& text) {
    auto r = DacTable::parse(text, "t.txt");
    return r.is_ok() ? std::string("accepted") : r.status().message();
  };
  EXPECT_EQ(msg("# c\n" + good + "thx b1 1 1 1\n"), "t.txt:17: probe 'thx' is not tha..the");
  EXPECT_EQ(msg(good + "tha b4 1 1 1\n"), "t.txt:16: component 'b4' is not b1, b2 or b3");
  EXPECT_EQ(msg(good + "tha b1 1 1 1\n"), "t.txt:16: tha b1 given twice");
  EXPECT_EQ(msg("tha b1 132000 x 1.25\n"), "t.txt:1: jump 'x' is not a number > 0");
  EXPECT_EQ(msg("tha b1 132000 1600\n"), "t.txt:1: expected 5 tokens (probe component threshold jump slope), found 4");
  EXPECT_EQ(msg("tha b1 132000 1600 nan\n"), "t.txt:1: slope 'nan' is not a number >= 0");
  EXPECT_EQ(msg(good.substr(good.find('\n') + 1)), "t.txt: no line for tha b1");
}

// --- FGH -------------------------------------------------------------------
// A field rising 100 counts a sample; the hardware adds J = 1600 from the
// sample whose true value reaches 132000 until it falls back to 131800.
std::vector<int32_t> fgh_rise_and_fall() {
  std::vector<int32_t> b;
  for (int k = 0; k < 10; ++k) b.push_back(131000 + 100 * k);  // 131000 .. 131900, true
  b.push_back(132000 + 1600);                                  // i = 10, jumped: 133600
  b.push_back(132100 + 1600);                                  // i = 11: 133700
  b.push_back(132000 + 1600);                                  // i = 12 (falling): 133600
  b.push_back(131900 + 1600);                                  // i = 13: 133500
  b.push_back(131800);                                         // i = 14: jumped back
  b.push_back(131700);                                         // i = 15
  b.push_back(131600);                                         // i = 16 (the last: s = 0 anyway)
  return b;
}

TEST(DacStep, FghJumpUpAndBackAtTheSlopedThresholds) {
  const auto b = fgh_rise_and_fall();
  // i = 10: db1 = |133600-131900| = 1700, db2 = 100, db = 1600; up = 132000 + 1.25*100 = 132125;
  // 133600 >= up, rising, 1600 >= 2*1600/3 = 1066.7: corr = -1600.
  EXPECT_EQ(dac_step(DataType::kFgh, kB1, 0, 0, b[8], b[9], b[10], 0), -1600);
  // i = 11: db1 = 100, db2 = 1700, db = 1600; down = 132000 - 1.25*1700 = 129875; 133700 > down: kept.
  EXPECT_EQ(dac_step(DataType::kFgh, kB1, 0, -1600, b[9], b[10], b[11], 0), -1600);
  // i = 14: db1 = |131800-133500| = 1700, db2 = 100, db = 1600; down = 131875; 131800 <= down,
  // falling: corr = 0.
  EXPECT_EQ(dac_step(DataType::kFgh, kB1, 0, -1600, b[12], b[13], b[14], 0), 0);
  // Negative control: at i = 14 a step of only 100 (db = 0 < 1066.7) does not reset.
  EXPECT_EQ(dac_step(DataType::kFgh, kB1, 0, -1600, 132000, 131900, 131800, 0), -1600);
  // A slow crossing without a jump (db = 0) is not a jump up.
  EXPECT_EQ(dac_step(DataType::kFgh, kB1, 0, 0, 132000, 132100, 132200, 0), 0);
  // A jump above 1e6 counts (db > 10^6) is not a DAC jump.
  EXPECT_EQ(dac_step(DataType::kFgh, kB1, 0, 0, 131800, 131900, 1200000, 0), 0);
}

TEST(DacSeries, FghWholeSeriesCorrectsExactlyTheJumpedSamples) {
  const auto b = fgh_rise_and_fall();
  DacSeries s;
  s.configure(DataType::kFgh, kB1);
  std::vector<int32_t> corr;
  for (size_t i = 0; i < b.size(); ++i) {
    const int32_t fin = s.push(b[i], 128);
    if (i > 0) corr.push_back(fin);
  }
  corr.push_back(0);  // the series' last sample
  const std::vector<int32_t> want = {0, 0, 0, 0, 0, 0, 0, 0, 0, 0, -1600, -1600, -1600, -1600, 0, 0, 0};
  EXPECT_EQ(corr, want);
  EXPECT_EQ(s.jumps(), 1u);
  for (size_t i = 0; i < b.size(); ++i) {
    // The corrected series is the smooth field: 131000 + 100 i rising, then falling.
    const int32_t truth =
        i <= 11 ? 131000 + 100 * static_cast<int32_t>(i) : 132100 - 100 * static_cast<int32_t>(i - 11);
    EXPECT_EQ(b[i] + want[i], truth) << "sample " << i;
  }
}

// --- FGE -------------------------------------------------------------------
TEST(DacStep, FgeNeedsNoJumpOnlyTheThreshold) {
  // i: b[i-2] = 131900, b[i-1] = 131950, b[i] = 132000: db2 = 50, up = 132000 + 1.25*50/16 = 132003.90625;
  // 132000 < up: no correction.
  EXPECT_EQ(dac_step(DataType::kFge, kB1, 0, 0, 131900, 131950, 132000, 0), 0);
  // b[i] = 132050 >= up (db2 = 50 again), rising: corr = -1600 without any jump in the data.
  EXPECT_EQ(dac_step(DataType::kFge, kB1, 0, 0, 131950, 132000, 132050, 0), -1600);
  // Falling but not rising is required only for the way up: 132050 after 132100 keeps 0.
  EXPECT_EQ(dac_step(DataType::kFge, kB1, 0, 0, 132150, 132100, 132050, 0), 0);
  // Back: db2 = |133000-133600| = 600, down = 132000 - 1.25*600/16 = 131953.125; 131990 > down: kept;
  EXPECT_EQ(dac_step(DataType::kFge, kB1, 0, -1600, 133600, 133000, 131990, 0), -1600);
  // 131950 <= down: reset (no "falling" or jump test for FGE).
  EXPECT_EQ(dac_step(DataType::kFge, kB1, 0, -1600, 133600, 133000, 131950, 0), 0);
}

// --- FGL (f = 4 Hz: g = 1.25 * |b[i+1]-b[i-1]|/2 * 4/128) ---------------------
TEST(DacStep, FglFullCorrectionAndNoCorrection) {
  // All three at 134000: g = 0, up = down = 132000, m1 = m2 = 134000 > up: corr = -J.
  EXPECT_EQ(dac_step(DataType::kFgl, kB1, 4, 0, 0, 134000, 134000, 134000), -1600);
  // All well below: m1, m2 < down: corr = 0 whatever it was.
  EXPECT_EQ(dac_step(DataType::kFgl, kB1, 4, -1600, 0, 131000, 131000, 131000), 0);
  // Between the two (m1 < down, m2 in [down, up]) no branch applies: corr kept.
  EXPECT_EQ(dac_step(DataType::kFgl, kB1, 4, -777, 0, 131990, 132000, 132000), -777);
}

TEST(DacStep, FglSpikeFiresThePeakBranchAfterTheNoCorrectionOne) {
  // b = 0, 200000, 0: g = 0, up = down = 132000; m1 = m2 = 100000 < down (branch 1: 0), but
  // b[i] > up and m2 <= down: w = 68000/200000 + 68000/200000 = 0.68; w J = 1088: corr = -1088.
  EXPECT_EQ(dac_step(DataType::kFgl, kB1, 4, 0, 0, 0, 200000, 0), -1088);
}

TEST(DacState, QuietAndSaturatedFramesTakeTheSteadyPathWithTheSameResult) {
  // Frames far below and far above the threshold (the steady path) mixed with
  // crossing ones, against the plain whole-series loop, for every data type.
  for (DataType type : {DataType::kFgl, DataType::kFgh, DataType::kFge}) {
    std::vector<int32_t> b;
    for (int k = 0; k < 300; ++k) b.push_back(100000 + (k % 5) * 7);  // quiet, below
    for (int k = 0; k < 40; ++k) b.push_back(100000 + k * 2000);      // rising through (with a jump)
    for (size_t k = 300; k < b.size(); ++k)
      if (b[k] >= 132000) b[k] += 1600;
    for (int k = 0; k < 300; ++k) b.push_back(181600 + (k % 3) * 5);  // far above, jumped
    for (int k = 0; k < 40; ++k) {                                    // falling through, jumping back below 130000
      const int32_t truth = 180000 - k * 2000;
      b.push_back(truth >= 130000 ? truth + 1600 : truth);
    }
    for (int k = 0; k < 300; ++k) b.push_back(90000 - (k % 4) * 3);  // quiet again
    const double rate = type == DataType::kFgh ? 128 : type == DataType::kFge ? 8 : 4;
    const auto want = whole_series(type, kB1, rate, b);
    for (size_t frame : {size_t{1}, size_t{5}, size_t{64}, size_t{1000}}) {
      DacState st;
      std::vector<int32_t> got = b, z1(b.size(), 0), z2(b.size(), 0);
      for (size_t off = 0; off < b.size(); off += frame) {
        const size_t len = std::min(frame, b.size() - off);
        st.correct_frame(0, type, rate, std::span<int32_t>(got.data() + off, len),
                         std::span<int32_t>(z1.data() + off, len), std::span<int32_t>(z2.data() + off, len));
      }
      for (size_t i = 0; i + 1 < b.size(); ++i) {
        const bool frame_final = (i + 1) % frame == 0;
        if (frame_final && type == DataType::kFgl) continue;
        ASSERT_EQ(got[i], b[i] + want[i]) << data_type_name(type) << " frame " << frame << " sample " << i;
      }
    }
  }
}

TEST(DacStep, FglPartialIncreasingAboveThreshold) {
  // b = 131000, 132400, 133800: g = 1.25 * 1400 / 32 = 54.6875, up = 132054.6875.
  // m1 = 131700 < up < m2 = 133100, up < b[i]: w = 0.5 + 345.3125/1400 = 0.74665178...;
  // w J = 1194.64: corr = -1195.
  EXPECT_EQ(dac_step(DataType::kFgl, kB1, 4, 0, 0, 131000, 132400, 133800), -1195);
}

TEST(DacStep, FglPartialIncreasingBelowThreshold) {
  // b = 131000, 131900, 134000: g = 1.25 * 1500 / 32 = 58.59375, up = 132058.59375.
  // m1 = 131450 < up < m2 = 132950, b[i] <= up, b[i] != b[i+1]:
  // w = 0.5 - 158.59375/2100 = 0.42447916...; w J = 679.17: corr = -679.
  EXPECT_EQ(dac_step(DataType::kFgl, kB1, 4, 0, 0, 131000, 131900, 134000), -679);
}

TEST(DacStep, FglPeakBothWeightFormulas) {
  // Peak with m2 in (down, up): b = 131800, 132100, 131900: g = 1.25 * 50 / 32 = 1.953125,
  // up = 132001.953125, down = 131998.046875, m2 = 132000.
  // w = 0.5 + 98.046875/300 = 0.82682291...; w J = 1322.92: corr = -1323.
  EXPECT_EQ(dac_step(DataType::kFgl, kB1, 4, 0, 0, 131800, 132100, 131900), -1323);
  // Peak with m2 <= down: b = 131800, 132100, 131880: g = 1.25 * 40 / 32 = 1.5625,
  // up = 132001.5625, down = 131998.4375, m1 = 131950, m2 = 131990 (branch 1 sets 0 first).
  // w = 98.4375/300 + 101.5625/220 = 0.328125 + 0.46164772... = 0.78977272...; w J = 1263.64: -1264.
  EXPECT_EQ(dac_step(DataType::kFgl, kB1, 4, 0, 0, 131800, 132100, 131880), -1264);
}

TEST(DacStep, FglPartialDecreasingBothWeightFormulas) {
  // b = 133800, 131700, 131500: g = 1.25 * 1150 / 32 = 44.921875, down = 131955.078125,
  // m1 = 132750 > down > m2 = 131600, down > b[i]: w = 0.5 - 255.078125/2100 = 0.37853422...;
  // w J = 605.65: corr = -606.
  EXPECT_EQ(dac_step(DataType::kFgl, kB1, 4, -1600, 0, 133800, 131700, 131500), -606);
  // b = 133700, 132000, 131600: g = 1.25 * 1050 / 32 = 41.015625, down = 131958.984375,
  // m1 = 132850 > down > m2 = 131800, b[i] >= down, b[i] != b[i+1]:
  // w = 0.5 + 41.015625/400 = 0.6025390625; w J = 964.06: corr = -964.
  EXPECT_EQ(dac_step(DataType::kFgl, kB1, 4, -1600, 0, 133700, 132000, 131600), -964);
}

TEST(DacStep, FglEqualNeighbourCasesCannotBeReached) {
  // The "b[i] == b[i+1]: w = 0.5" alternatives of the increasing and the
  // decreasing branch sit behind conditions they contradict (b[i] <= up < m2 =
  // b[i], resp. b[i] >= down > m2 = b[i]), so equal neighbours never give 0.5:
  // here m2 = b[i] = b[i+1] and neither partial branch applies.
  EXPECT_EQ(dac_step(DataType::kFgl, kB1, 4, 0, 0, 131000, 132000, 132000), 0);
  EXPECT_EQ(dac_step(DataType::kFgl, kB1, 4, -1600, 0, 133000, 131990, 131990), -1600);
}

TEST(DacStep, FglThresholdScalesWithTheRate) {
  // Same samples as the increasing-above case at f = 16 Hz: g = 1.25 * 1400 * 16/128 = 218.75,
  // up = 132218.75; w = 0.5 + 181.25/1400 = 0.62946428...; w J = 1007.14: corr = -1007.
  EXPECT_EQ(dac_step(DataType::kFgl, kB1, 16, 0, 0, 131000, 132400, 133800), -1007);
}

// A spinning field of ~4000 nT amplitude crossing the threshold twice a spin,
// with the hardware's jump added while above it.
std::vector<int32_t> perigee_counts(double rate, size_t n, const DacParams& p, uint32_t seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, 3.0);
  std::vector<int32_t> b(n);
  const double amp = 4000.0 / (25000.0 / 8388608.0);  // counts
  for (size_t i = 0; i < n; ++i) {
    const double t = static_cast<double>(i) / rate;
    const double truth = amp * std::sin(2 * M_PI * t / 3.0) + 20000.0 + noise(rng);
    b[i] = static_cast<int32_t>(std::lround(truth + (truth >= p.threshold ? p.jump : 0.0)));
  }
  return b;
}

TEST(DacState, FrameSplitChangesOnlyFrameFinalFglSamples) {
  for (DataType type : {DataType::kFgl, DataType::kFgh, DataType::kFge}) {
    const double rate = type == DataType::kFgh ? 128 : type == DataType::kFge ? 8 : 16;
    const size_t n = 5000;
    const DacTable& tab = DacTable::builtin();
    std::vector<std::vector<int32_t>> comp(3);
    std::vector<std::vector<int32_t>> want(3);
    for (size_t c = 0; c < 3; ++c) {
      comp[c] = perigee_counts(rate, n, tab.at(2, c), 7 + static_cast<uint32_t>(c));
      want[c] = whole_series(type, tab.at(2, c), rate, comp[c]);
    }
    size_t nonzero = 0;
    for (int32_t v : want[0]) nonzero += v != 0;
    ASSERT_GT(nonzero, 100u) << "the series must cross the threshold";
    for (size_t frame : {size_t{1}, size_t{7}, size_t{128}, size_t{4096}}) {
      DacState st(tab);
      std::vector<std::vector<int32_t>> got = comp;
      for (size_t off = 0; off < n; off += frame) {
        const size_t len = std::min(frame, n - off);
        st.correct_frame(2, type, rate, std::span<int32_t>(got[0].data() + off, len),
                         std::span<int32_t>(got[1].data() + off, len), std::span<int32_t>(got[2].data() + off, len));
      }
      size_t differing = 0;
      for (size_t c = 0; c < 3; ++c)
        for (size_t i = 0; i < n; ++i) {
          const int32_t exact = comp[c][i] + want[c][i];
          if (got[c][i] == exact) continue;
          const bool frame_final = (i + 1) % frame == 0 || i + 1 == n;
          // FGH/FGE differ only at the series' very end (the mission gives its last sample 0).
          EXPECT_TRUE(frame_final && (type == DataType::kFgl || i + 1 == n))
              << data_type_name(type) << " frame " << frame << " comp " << c << " sample " << i;
          ++differing;
        }
      if (type != DataType::kFgl) {
        EXPECT_LE(differing, 3u);
      }
    }
  }
}

TEST(DacSeries, StateAfterAnySplitEqualsTheWholeSeries) {
  // The state (the next final) is the same whatever came before as frames:
  // the sample after each frame boundary gets exactly the whole-series value.
  const DacParams p = DacTable::builtin().at(0, 1);
  const auto b = perigee_counts(4, 3000, p, 3);
  const auto want = whole_series(DataType::kFgl, p, 4, b);
  DacSeries s;
  s.configure(DataType::kFgl, p);
  for (size_t i = 0; i < b.size(); ++i) {
    const int32_t fin = s.push(b[i], 4);
    if (i > 0 && i + 1 < b.size()) {
      ASSERT_EQ(fin, want[i - 1]) << i;
    }
    (void)s.provisional();  // asking must not disturb the state
  }
}

TEST(DacSeries, FglProvisionalExtrapolatesTheNextSample) {
  DacSeries s;
  s.configure(DataType::kFgl, kB1);
  for (int32_t v : {130000, 131000}) s.push(v, 4);
  EXPECT_EQ(s.provisional(), 0);  // index 1: the loop starts at 2
  s.push(132400, 4);
  // Newest i = 2: b[i-1] = 131000, b[i] = 132400, b[i+1] := 2*132400-131000 = 133800: the
  // increasing-above case worked out above: -1195.
  EXPECT_EQ(s.provisional(), -1195);
  // The true next sample stays below: m2 < up; the final value is then computed from it.
  EXPECT_EQ(s.push(131900, 4), dac_step(DataType::kFgl, kB1, 4, 0, 0, 131000, 132400, 131900));
}

TEST(DacState, ResetRestartsTheSeries) {
  DacState st;
  std::vector<int32_t> a = {134000, 134000, 134000, 134000, 134000};
  std::vector<int32_t> z(5, 0);
  std::vector<int32_t> b1 = a, b2 = z, b3 = z;
  st.correct_frame(0, DataType::kFgl, 4, b1, b2, b3);
  EXPECT_EQ(b1[2], 134000 - 1600);
  st.reset_probe(0);
  std::vector<int32_t> c1 = a, c2 = z, c3 = z;
  st.correct_frame(0, DataType::kFgl, 4, c1, c2, c3);
  EXPECT_EQ(c1[0], 134000);  // samples 0 and 1 of a new series are never corrected
  EXPECT_EQ(c1[1], 134000);
  EXPECT_EQ(c1[2], 134000 - 1600);
}

TEST(DacCorrection, SaturatesInsteadOfOverflowing) {
  EXPECT_EQ(add_correction(INT32_MIN + 5, -1600), INT32_MIN);
  EXPECT_EQ(add_correction(INT32_MAX, 5), INT32_MAX);
  EXPECT_EQ(add_correction(134000, -1600), 132400);
}

}  // namespace
}  // namespace fgmcal
