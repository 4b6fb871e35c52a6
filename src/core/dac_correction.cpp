#include "fgmcal/dac_correction.h"

#include <charconv>
#include <cmath>
#include <fstream>
#include <limits>
#include <sstream>

#include "dac_table_builtin.h"  // generated from deploy/dac/thm_fgm_dac_corrections.txt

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

// IDL's round(): halves away from zero, as std::round.
int32_t neg_round_jump(double w, double jump) {
  return clamp32(-std::round(w * jump));
}

}  // namespace

Result<DacTable> DacTable::parse(std::string_view text, std::string name) {
  DacTable t;
  t.name_ = name;
  bool seen[kNumProbes][3] = {};
  size_t pos = 0, line_no = 0;
  while (pos < text.size()) {
    size_t end = text.find('\n', pos);
    if (end == std::string_view::npos) end = text.size();
    std::string_view line = text.substr(pos, end - pos);
    pos = end + 1;
    ++line_no;
    const std::string where = name + ":" + std::to_string(line_no) + ": ";
    std::string_view tok[6];
    size_t n = 0, i = 0;
    while (i < line.size()) {
      while (i < line.size() && (line[i] == ' ' || line[i] == '\t' || line[i] == '\r')) ++i;
      if (i >= line.size()) break;
      size_t j = i;
      while (j < line.size() && line[j] != ' ' && line[j] != '\t' && line[j] != '\r') ++j;
      if (n < 6) tok[n] = line.substr(i, j - i);
      ++n;
      i = j;
    }
    if (n == 0 || tok[0][0] == '#') continue;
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
  }
  for (size_t p = 0; p < kNumProbes; ++p)
    for (size_t c = 0; c < 3; ++c)
      if (!seen[p][c]) {
        return Status::parse_error(name + ": no line for " + kProbeNames[p] + " b" + std::to_string(c + 1));
      }
  return t;
}

Result<DacTable> DacTable::load(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return Status::io_error(path + ": cannot open DAC table");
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

int32_t dac_step(DataType type, const DacParams& p, double f, int32_t corr, int64_t bm2, int64_t bm1, int64_t b,
                 int64_t bp1) {
  const double T = p.threshold, J = p.jump, S = p.slope;
  const double x = static_cast<double>(b), xm1 = static_cast<double>(bm1);
  if (type == DataType::kFgh || type == DataType::kFge) {
    const double db1 = std::fabs(x - xm1);
    const double db2 = std::fabs(xm1 - static_cast<double>(bm2));
    const double db = std::fabs(db1 - db2);
    if (type == DataType::kFgh) {
      const double up = T + S * db2, down = T - S * db2;
      if (corr == 0 && x >= up && x >= xm1 && db <= 1e6 && db >= J * (2.0 / 3.0)) corr = clamp32(-J);
      if (corr != 0 && x <= down && x <= xm1 && db <= 1e6 && db >= J * (2.0 / 3.0)) corr = 0;
    } else {
      const double up = T + S * db2 / 16.0, down = T - S * db2 / 16.0;
      if (corr == 0 && x >= up && x >= xm1) corr = clamp32(-J);
      if (corr != 0 && x <= down) corr = 0;
    }
    return corr;
  }
  // FGL: averaged data, the crossing is guessed from the neighbours. The
  // operation order follows the mission's expression, so ties break alike.
  const double xp1 = static_cast<double>(bp1);
  const double g = S * (std::fabs(xp1 - xm1) / 2.0) * (f / 128.0);
  const double up = T + g, down = T - g;
  const double m1 = (xm1 + x) / 2.0, m2 = (x + xp1) / 2.0;
  if (m1 < down && m2 < down) corr = 0;
  if (m1 < up && x > up && m2 < up) {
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

void DacSeries::reset() {
  n_ = 0;
  corr_ = 0;
  newest_ = 0;
  f_ = 0.0;
  h_[0] = h_[1] = h_[2] = 0;
}

int32_t DacSeries::push(int32_t b, double rate) {
  const uint64_t j = n_;  // index of b in the series
  if (j == 0) f_ = rate;
  int32_t prev_final = 0;
  const int32_t before = corr_;
  if (type_ == DataType::kFgl) {
    // The step for i = j - 1 needs b[j-2], b[j-1] and b[j]; the loop starts at i = 2.
    if (j >= 3) {
      corr_ = dac_step(type_, p_, f_, corr_, 0, h_[1], h_[2], b);
      prev_final = corr_;
    }
  } else {
    prev_final = newest_;  // the step for j - 1 did not need b[j]
    if (j >= 2) {
      corr_ = dac_step(type_, p_, f_, corr_, h_[1], h_[2], b, 0);
      newest_ = corr_;
    } else {
      newest_ = 0;
    }
  }
  if (before == 0 && corr_ != 0) ++jumps_;
  h_[0] = h_[1];
  h_[1] = h_[2];
  h_[2] = b;
  ++n_;
  return prev_final;
}

int32_t DacSeries::provisional() const {
  if (n_ == 0) return 0;
  if (type_ != DataType::kFgl) return newest_;
  const uint64_t j = n_ - 1;  // index of the newest sample
  if (j < 2) return 0;
  return dac_step(type_, p_, f_, corr_, 0, h_[1], h_[2], 2 * h_[2] - h_[1]);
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
  uint64_t jumps_before = 0, jumps_after = 0;
  size_t changed = 0;
  for (size_t c = 0; c < 3; ++c) {
    DacSeries& s = series(probe, type, c);
    jumps_before += s.jumps();
    std::span<int32_t> b = comps[c];
    for (size_t k = 0; k < n; ++k) {
      const int32_t fin = s.push(b[k], rate);  // b[k] is still raw here; b[k-1] is corrected after its successor
      if (k > 0 && fin != 0) {
        b[k - 1] = add_correction(b[k - 1], fin);
        ++changed;
      }
    }
    const int32_t prov = s.provisional();
    if (prov != 0) {
      b[n - 1] = add_correction(b[n - 1], prov);
      ++changed;
    }
    jumps_after += s.jumps();
  }
  r.corrections = changed;
  r.jumps = jumps_after - jumps_before;
  return r;
}

}  // namespace fgmcal
