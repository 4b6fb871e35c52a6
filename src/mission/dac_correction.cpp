#include "fgmcal/dac_correction.h"

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <sstream>

#include "dac_table_builtin.h"
#include "fgmcal/line_fields.h"  // generated from deploy/dac/thm_fgm_dac_corrections.txt

namespace fgmcal {
namespace {

bool parse_finite(std::string_view tok, double* out) {
  const auto [ptr, ec] = std::from_chars(tok.data(), tok.data() + tok.size(), *out);
  return ec == std::errc() && ptr == tok.data() + tok.size() && std::isfinite(*out);
}

int32_t clamp32(double v) {
  if (v >= 2147483647.0) return std::numeric_limits<int32_t>::max();
  if (v <= -2147483648.0) return std::numeric_limits<int32_t>::min();
  return static_cast<int32_t>(v);
}

// The window bounds of the steady path: one vector pass (pminsd/pmaxsd need
// SSE4.1, so clones as for the kernel; the baseline build is plain x86-64).
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__) && !defined(FGMCAL_NO_CLONES)
__attribute__((target_clones("avx512f", "avx2", "default")))
#endif
void minmax_i32(const int32_t* b, size_t n, int32_t* lo, int32_t* hi) {
  int32_t l = b[0], h = b[0];
  for (size_t i = 0; i < n; ++i) {
    l = b[i] < l ? b[i] : l;
    h = b[i] > h ? b[i] : h;
  }
  *lo = l;
  *hi = h;
}

// IDL's round(): halves away from zero, as std::round.
int32_t neg_round_jump(double w, double jump) {
  return clamp32(-std::round(w * jump));
}

}  // namespace

Result<DacTable> DacTable::parse(std::string_view text, std::string name) {
  DacTable t;
  t.name_ = name;
  bool seen[kNumProbes][3] = {};
  const Status st = details::for_each_line(text, [&](std::string_view line, size_t line_no) -> Status {
    const std::string where = name + ":" + std::to_string(line_no) + ": ";
    std::string_view tok[6];
    size_t n = 0;
    details::for_each_field(line, [&](std::string_view f) {
      if (n < 6) tok[n] = f;
      ++n;
    });
    if (n == 0 || tok[0][0] == '#') return Status::ok();
    if (n != 5) {
      return Status::parse_error(where + "expected 5 tokens (probe component threshold jump slope), found " +
                                 std::to_string(n));
    }
    const int probe = probe_index(tok[0]);
    if (probe < 0) return Status::parse_error(where + "probe '" + std::string(tok[0]) + "' is not tha..the");
    if (tok[1] != "b1" && tok[1] != "b2" && tok[1] != "b3") {
      return Status::parse_error(where + "component '" + std::string(tok[1]) + "' is not b1, b2 or b3");
    }
    const size_t comp = static_cast<size_t>(tok[1][1] - '1');
    DacParams p;
    if (!parse_finite(tok[2], &p.threshold) || !(p.threshold > 0)) {
      return Status::parse_error(where + "threshold '" + std::string(tok[2]) + "' is not a number > 0");
    }
    if (!parse_finite(tok[3], &p.jump) || !(p.jump > 0)) {
      return Status::parse_error(where + "jump '" + std::string(tok[3]) + "' is not a number > 0");
    }
    if (!parse_finite(tok[4], &p.slope) || p.slope < 0) {
      return Status::parse_error(where + "slope '" + std::string(tok[4]) + "' is not a number >= 0");
    }
    if (seen[probe][comp]) {
      return Status::parse_error(where + std::string(tok[0]) + " " + std::string(tok[1]) + " given twice");
    }
    seen[probe][comp] = true;
    t.p_[static_cast<size_t>(probe)][comp] = p;
    return Status::ok();
  });
  if (!st.is_ok()) return st;
  for (size_t p = 0; p < kNumProbes; ++p)
    for (size_t c = 0; c < 3; ++c)
      if (!seen[p][c]) {
        return Status::parse_error(name + ": no line for " + kProbeNames[p] + " b" + std::to_string(c + 1));
      }
  return t;
}

Result<DacTable> DacTable::load(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return Status::io_error(path + ": cannot open DAC table: " + std::strerror(errno));
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad()) return Status::io_error(path + ": read error");
  return parse(ss.str(), path);
}

const DacTable& DacTable::builtin() {
  // The shipped file is parsed by the same code; it is checked by a test, so
  // a bad edit fails the build's tests rather than this.
  static const DacTable t = [] {
    auto r = parse(kBuiltinDacTable, "deploy/dac/thm_fgm_dac_corrections.txt (built in)");
    return r.is_ok() ? r.value() : DacTable{};
  }();
  return t;
}

namespace {

// One step for data type kType (see dac_step). Inlined into the frame loop:
// the state lives in registers there, not in the members (which the
// compiler would otherwise reload after every store through the int32 span).
template <DataType kType>
inline int32_t step(const DacParams& p, double f, int32_t corr, int64_t bm2, int64_t bm1, int64_t b, int64_t bp1) {
  const double T = p.threshold, J = p.jump, S = p.slope;
  const double x = static_cast<double>(b), xm1 = static_cast<double>(bm1);
  if constexpr (kType == DataType::kFgh || kType == DataType::kFge) {
    (void)f;
    (void)bp1;
    const double db1 = std::fabs(x - xm1);
    const double db2 = std::fabs(xm1 - static_cast<double>(bm2));
    const double db = std::fabs(db1 - db2);
    if constexpr (kType == DataType::kFgh) {
      const double up = T + S * db2, down = T - S * db2;
      if (corr == 0 && x >= up && x >= xm1 && db <= 1e6 && db >= J * (2.0 / 3.0)) corr = clamp32(-J);
      if (corr != 0 && x <= down && x <= xm1 && db <= 1e6 && db >= J * (2.0 / 3.0)) corr = 0;
    } else {
      const double up = T + S * db2 / 16.0, down = T - S * db2 / 16.0;
      if (corr == 0 && x >= up && x >= xm1) corr = clamp32(-J);
      if (corr != 0 && x <= down) corr = 0;
    }
    return corr;
  } else {
    (void)bm2;
    // FGL: averaged data, the crossing is guessed from the neighbours. The
    // operation order follows the mission's expression, so ties break alike.
    const double xp1 = static_cast<double>(bp1);
    const double g = S * (std::fabs(xp1 - xm1) / 2.0) * (f / 128.0);
    const double up = T + g, down = T - g;
    const double m1 = (xm1 + x) / 2.0, m2 = (x + xp1) / 2.0;
    if (m1 < down && m2 < down) corr = 0;
    if (m1 < up && x > up && m2 < up) {  // a peak: b[i-1] < b[i] > b[i+1]
      const double w = m2 > down ? 0.5 + (x - up) / (x - xm1) : (x - up) / (x - xm1) + (x - down) / (x - xp1);
      corr = neg_round_jump(w, J);
    }
    if (m1 < up && up < m2) {
      double w;
      if (up < x)
        w = 0.5 + (x - up) / (x - xm1);
      else if (x == xp1)
        w = 0.5;
      else
        w = 0.5 - (up - x) / (xp1 - x);
      corr = neg_round_jump(w, J);
    }
    if (m1 > up && m2 > up) corr = clamp32(-J);
    if (m1 > down && down > m2) {
      double w;
      if (down > x)
        w = 0.5 - (down - x) / (xm1 - x);
      else if (x == xp1)
        w = 0.5;
      else
        w = 0.5 + (x - down) / (x - xp1);
      corr = neg_round_jump(w, J);
    }
    return corr;
  }
}

}  // namespace

int32_t dac_step(DataType type, const DacParams& p, double f, int32_t corr, int64_t bm2, int64_t bm1, int64_t b,
                 int64_t bp1) {
  switch (type) {
    case DataType::kFgh:
      return step<DataType::kFgh>(p, f, corr, bm2, bm1, b, bp1);
    case DataType::kFge:
      return step<DataType::kFge>(p, f, corr, bm2, bm1, b, bp1);
    case DataType::kFgl:
      break;
  }
  return step<DataType::kFgl>(p, f, corr, bm2, bm1, b, bp1);
}

void DacSeries::reset() {
  n_ = 0;
  corr_ = 0;
  newest_ = 0;
  f_ = 0.0;
  h1_ = h2_ = 0;
}

int32_t DacSeries::push(int32_t b, double rate) {
  int32_t one[1] = {b};
  int32_t fin = 0;
  run(std::span<int32_t>(one, 1), rate, &fin);
  return fin;
}

template <DataType kType>
bool DacSeries::run_steady(std::span<int32_t> b, Run* r, int32_t* first_final) {
  // Far from the threshold the state cannot change, and every final
  // correction is the current one: below (corr == 0) no test can fire; above
  // with the full jump (corr == -J) each step gives -J again. Proven bounds,
  // branch by branch (the FGL g is at most S * range/2 * f/128 over the window):
  //   FGH/FGE below: b < T <= up;  above: b > T >= down.
  //   FGL below: every b < T - gmax = min(down): m1, m2 < down, b < up.
  //   FGL above: every b > T + gmax = max(up): m1, m2 > up (branch 4 only).
  // Checked with integer min/max over the window (vectorised), so a quiet
  // field costs about a memory pass instead of the step per sample.
  if (n_ < 3 || b.empty()) return false;
  int64_t lo = std::min(h1_, h2_), hi = std::max(h1_, h2_);
  int32_t bl = 0, bh = 0;
  minmax_i32(b.data(), b.size(), &bl, &bh);
  lo = std::min<int64_t>(lo, bl);
  hi = std::max<int64_t>(hi, bh);
  double gmax = 0.0;
  if constexpr (kType == DataType::kFgl) gmax = p_.slope * (static_cast<double>(hi - lo) / 2.0) * (f_ / 128.0);
  const int32_t full = clamp32(-p_.jump);
  const size_t m = b.size();
  const int64_t raw_prev = m >= 2 ? b[m - 2] : h2_, raw_last = b[m - 1];
  if (corr_ == 0 && static_cast<double>(hi) < p_.threshold - gmax) {
    if (first_final) *first_final = kType == DataType::kFgl ? 0 : newest_;
  } else if (corr_ != 0 && (kType != DataType::kFgl || corr_ == full) &&
             static_cast<double>(lo) > p_.threshold + gmax) {
    if (first_final) *first_final = kType == DataType::kFgl ? corr_ : newest_;
    const int32_t c = corr_;
    for (size_t k = 0; k + 1 < m; ++k) b[k] = add_correction(b[k], c);
    r->corrections = m - 1;
  } else {
    return false;
  }
  n_ += m;
  h1_ = raw_prev;
  h2_ = raw_last;
  return true;
}

template <DataType kType>
DacSeries::Run DacSeries::run_typed(std::span<int32_t> b, double rate, int32_t* first_final) {
  // Blocks of 32 samples: even at perigee a component is near the threshold
  // for a few samples twice a spin (384 FGH samples), so most blocks take
  // the steady path; a block boundary hands its last sample's final
  // correction to the next block, exactly as a frame boundary would.
  constexpr size_t kBlock = 32;
  Run r;
  if (run_steady<kType>(b, &r, first_final)) return r;  // the common case: a quiet frame in one pass
  const size_t m = b.size();
  for (size_t off = 0; off < m; off += kBlock) {
    const std::span<int32_t> sub = b.subspan(off, std::min(kBlock, m - off));
    int32_t fin = 0;
    Run part;
    if (!run_steady<kType>(sub, &part, &fin)) part = run_slow<kType>(sub, rate, &fin);
    if (off == 0) {
      if (first_final) *first_final = fin;
    } else if (fin != 0) {
      b[off - 1] = add_correction(b[off - 1], fin);
      ++r.corrections;
    }
    r.corrections += part.corrections;
    r.jumps += part.jumps;
  }
  return r;
}

template <DataType kType>
DacSeries::Run DacSeries::run_slow(std::span<int32_t> b, double rate, int32_t* first_final) {
  Run r;
  // The state in locals for the loop (see step()).
  uint64_t n = n_;
  int64_t h1 = h1_, h2 = h2_;  // b[j-2], b[j-1]
  int32_t corr = corr_, newest = newest_;
  uint64_t jumps = jumps_;
  if (n == 0 && !b.empty()) f_ = rate;
  const double f = f_;
  const size_t m = b.size();
  for (size_t k = 0; k < m; ++k) {
    const int64_t x = b[k];  // still raw: b[k-1] is corrected only below
    const int32_t before = corr;
    int32_t fin = 0;
    if constexpr (kType == DataType::kFgl) {
      // The step for i = j - 1 needs b[j-2], b[j-1] and b[j]; the loop starts at i = 2.
      if (n >= 3) fin = corr = step<kType>(p_, f, corr, 0, h1, h2, x);
    } else {
      fin = newest;  // the step for j - 1 did not need b[j]
      newest = n >= 2 ? (corr = step<kType>(p_, f, corr, h1, h2, x, 0)) : 0;
    }
    jumps += before == 0 && corr != 0;
    h1 = h2;
    h2 = x;
    ++n;
    if (k == 0) {
      if (first_final) *first_final = fin;  // the previous frame's last sample: already emitted
    } else if (fin != 0) {
      b[k - 1] = add_correction(b[k - 1], fin);
      ++r.corrections;
    }
  }
  r.jumps = jumps - jumps_;
  n_ = n;
  h1_ = h1;
  h2_ = h2;
  corr_ = corr;
  newest_ = newest;
  jumps_ = jumps;
  return r;
}

DacSeries::Run DacSeries::run(std::span<int32_t> b, double rate, int32_t* first_final) {
  switch (type_) {
    case DataType::kFgh:
      return run_typed<DataType::kFgh>(b, rate, first_final);
    case DataType::kFge:
      return run_typed<DataType::kFge>(b, rate, first_final);
    case DataType::kFgl:
      break;
  }
  return run_typed<DataType::kFgl>(b, rate, first_final);
}

int32_t DacSeries::provisional() const {
  if (n_ == 0) return 0;
  if (type_ != DataType::kFgl) return newest_;
  if (n_ - 1 < 2) return 0;  // the newest sample's index: the loop starts at 2
  return step<DataType::kFgl>(p_, f_, corr_, 0, h1_, h2_, 2 * h2_ - h1_);
}

int32_t add_correction(int32_t b, int32_t s) {
  const int64_t v = static_cast<int64_t>(b) + s;
  if (v > std::numeric_limits<int32_t>::max()) return std::numeric_limits<int32_t>::max();
  if (v < std::numeric_limits<int32_t>::min()) return std::numeric_limits<int32_t>::min();
  return static_cast<int32_t>(v);
}

DacState::DacState(const DacTable& table) {
  for (size_t p = 0; p < kNumProbes; ++p)
    for (size_t t = 0; t < 3; ++t)
      for (size_t c = 0; c < 3; ++c)
        series(p, static_cast<DataType>(t), c).configure(static_cast<DataType>(t), table.at(p, c));
}

void DacState::reset_probe(size_t probe) {
  for (size_t t = 0; t < 3; ++t)
    for (size_t c = 0; c < 3; ++c) series(probe, static_cast<DataType>(t), c).reset();
}

DacState::FrameResult DacState::correct_frame(size_t probe, DataType type, double rate, std::span<int32_t> b1,
                                              std::span<int32_t> b2, std::span<int32_t> b3) {
  FrameResult r;
  const size_t n = b1.size();
  if (n == 0) return r;
  std::span<int32_t> comps[3] = {b1, b2, b3};
  for (size_t c = 0; c < 3; ++c) {
    DacSeries& s = series(probe, type, c);
    const DacSeries::Run run = s.run(comps[c], rate, nullptr);
    r.corrections += run.corrections;
    r.jumps += run.jumps;
    // The frame rule: the last sample gets its provisional correction.
    const int32_t prov = s.provisional();
    if (prov != 0) {
      comps[c][n - 1] = add_correction(comps[c][n - 1], prov);
      ++r.corrections;
    }
  }
  return r;
}

}  // namespace fgmcal
