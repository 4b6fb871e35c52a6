#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <cstring>

#include "fgmcal/hapi.h"
#include "fgmcal/iso_time.h"

namespace fgmcal {
namespace {

constexpr int64_t kUsPerDay = 86'400'000'000LL;  // parse_hapi_time's

// Reads exactly `n` digits at s[*pos]; false if they are not all digits.
bool digits(std::string_view s, size_t* pos, size_t n, long long* v) {
  if (*pos + n > s.size()) return false;
  long long x = 0;
  for (size_t i = 0; i < n; ++i) {
    const char c = s[*pos + i];
    if (c < '0' || c > '9') return false;
    x = x * 10 + (c - '0');
  }
  *pos += n;
  *v = x;
  return true;
}

size_t count_digits(std::string_view s, size_t pos) {
  size_t n = 0;
  while (pos + n < s.size() && s[pos + n] >= '0' && s[pos + n] <= '9') ++n;
  return n;
}

void put2(char* p, unsigned v) {
  p[0] = static_cast<char>('0' + v / 10);
  p[1] = static_cast<char>('0' + v % 10);
}

// An integral double as int64, or INT64_MIN where it has none (NaN, beyond
// +-2^63: what glibc's llround gives there on x86-64, and no undefined cast).
int64_t to_int64(double r) {
  return r >= -9.2e18 && r <= 9.2e18 ? static_cast<int64_t>(r) : INT64_MIN;
}

// std::llround's value as a double, without the libc call (it was a call a
// sample), in operations a loop can vectorise: x - trunc(x) is exact
// (Sterbenz's lemma for |x| >= 1), so the halfway test is too, and halves go
// away from zero.
inline double round_half_away_exact(double x) {
  double r = std::trunc(x);
  const double frac = x - r;
  r += frac >= 0.5 ? 1.0 : 0.0;
  r -= frac <= -0.5 ? 1.0 : 0.0;
  return r;
}

int64_t round_half_away(double x) {
  return to_int64(round_half_away_exact(x));
}

// Characters 19..26 of a time, '.', the six digits of the microseconds and
// 'Z', as two halves looked up by the first and last three digits and OR-ed
// in a register: one division a sample instead of three, and one store.
struct FractionHalves {
  uint64_t first[1000];  // '.' and three digits: bytes 0..3
  uint64_t last[1000];   // three digits and 'Z': bytes 4..7
};

constexpr FractionHalves make_fraction_halves() {
  static_assert(std::endian::native == std::endian::little, "the first character in the lowest byte");
  FractionHalves h{};
  for (unsigned v = 0; v < 1000; ++v) {
    const uint64_t d0 = '0' + v / 100, d1 = '0' + v / 10 % 10, d2 = '0' + v % 10;
    h.first[v] = uint64_t{'.'} | d0 << 8 | d1 << 16 | d2 << 24;
    h.last[v] = d0 << 32 | d1 << 40 | d2 << 48 | uint64_t{'Z'} << 56;
  }
  return h;
}

constexpr FractionHalves kFractionHalves = make_fraction_halves();

// REQUIRES: m < 1'000'000.
inline uint64_t fraction_chars(unsigned m) {
  return kFractionHalves.first[m / 1000] | kFractionHalves.last[m % 1000];
}

inline void put_fraction(char* out, unsigned m) {
  const uint64_t chars = fraction_chars(m);
  std::memcpy(out, &chars, 8);
}

}  // namespace

std::optional<int64_t> parse_hapi_time(std::string_view s) {
  if (!s.empty() && s.back() == 'Z') s.remove_suffix(1);
  size_t pos = 0;
  long long year = 0, month = 1, day = 1, hour = 0, minute = 0, second = 0;
  if (count_digits(s, 0) != 4 || !digits(s, &pos, 4, &year)) return std::nullopt;
  long long days = 0;
  if (pos < s.size() && s[pos] == '-') {
    ++pos;
    const size_t n = count_digits(s, pos);
    if (n == 3) {  // day of year
      long long doy = 0;
      digits(s, &pos, 3, &doy);
      if (doy < 1 || doy > (is_leap_year(year) ? 366 : 365)) return std::nullopt;
      days = days_from_civil(year, 1, 1) + doy - 1;
    } else if (n == 2) {
      digits(s, &pos, 2, &month);
      if (month < 1 || month > 12) return std::nullopt;
      if (pos < s.size() && s[pos] == '-') {
        ++pos;
        if (count_digits(s, pos) != 2 || !digits(s, &pos, 2, &day)) return std::nullopt;
        if (day < 1 || day > days_in_month(year, static_cast<unsigned>(month))) return std::nullopt;
      }
      days = days_from_civil(year, static_cast<unsigned>(month), static_cast<unsigned>(day));
    } else {
      return std::nullopt;
    }
  } else {
    days = days_from_civil(year, 1, 1);
  }
  int64_t frac_us = 0;
  if (pos < s.size()) {
    if (s[pos] != 'T') return std::nullopt;
    ++pos;
    if (count_digits(s, pos) != 2 || !digits(s, &pos, 2, &hour)) return std::nullopt;
    int fields = 1;
    while (fields < 3 && pos < s.size() && s[pos] == ':') {
      ++pos;
      long long v = 0;
      if (count_digits(s, pos) != 2 || !digits(s, &pos, 2, &v)) return std::nullopt;
      (fields == 1 ? minute : second) = v;
      ++fields;
    }
    if (pos < s.size() && s[pos] == '.') {
      // A fraction of the last field given (seconds; the spec's own example
      // "T00:00.000Z" puts one on minutes). Digits past the microsecond
      // round up, so a start or stop between two microseconds keeps the
      // later one: [start, stop) stays exact on the microsecond grid.
      ++pos;
      const size_t n = count_digits(s, pos);
      if (n == 0 || fields < 2) return std::nullopt;
      const int64_t unit_us = fields == 3 ? 1'000'000 : 60'000'000;
      // The fraction as an exact decimal, scaled to the field's unit.
      long double f = 0, scale = 1;
      bool beyond = false;
      for (size_t i = 0; i < n; ++i) {
        scale /= 10;
        f += (s[pos + i] - '0') * scale;
      }
      pos += n;
      const long double us = f * unit_us;
      frac_us = static_cast<int64_t>(std::floor(us));
      beyond = us - static_cast<long double>(frac_us) > 1e-9L;
      if (beyond) ++frac_us;
    }
    if (pos != s.size()) return std::nullopt;
    if (minute > 59 || second > 60) return std::nullopt;
    if (hour > 24 || (hour == 24 && (minute != 0 || second != 0 || frac_us != 0))) return std::nullopt;
  } else if (pos != s.size()) {
    return std::nullopt;
  }
  return days * kUsPerDay + ((hour * 60 + minute) * 60 + second) * 1'000'000LL + frac_us;
}

void HapiTimeFormatter::format(int64_t us, char* out) {
  int64_t sec = us / 1'000'000, micro = us % 1'000'000;
  if (micro < 0) {
    micro += 1'000'000;
    --sec;
  }
  // A stream's samples mostly share their second with the one before: then
  // only the six microsecond digits are new (the date and clock are copied).
  if (sec != sec_) format_second(sec);
  std::memcpy(out, second_, 19);
  put_fraction(out + 19, static_cast<unsigned>(micro));
}

void HapiTimeFormatter::format_second(int64_t sec) {
  int64_t day = sec / 86400, rem = sec % 86400;
  if (rem < 0) {
    rem += 86400;
    --day;
  }
  if (day != day_) {
    const CivilDate date = civil_from_days(day);
    const long long y = date.year;
    const unsigned yy = static_cast<unsigned>(y < 0 ? 0 : y > 9999 ? 9999 : y);
    put2(date_, yy / 100);
    put2(date_ + 2, yy % 100);
    date_[4] = '-';
    put2(date_ + 5, date.month);
    date_[7] = '-';
    put2(date_ + 8, date.day);
    day_ = day;
  }
  std::memcpy(second_, date_, 10);
  second_[10] = 'T';
  const auto secs = static_cast<unsigned>(rem);
  put2(second_ + 11, secs / 3600);
  second_[13] = ':';
  put2(second_ + 14, secs / 60 % 60);
  second_[16] = ':';
  put2(second_ + 17, secs % 60);
  second_[19] = '.';
  sec_ = sec;
}

namespace {

// sample_time_us of samples i0 .. i0 + n - 1, as exact integers in doubles:
// the same operations in the same order (no contraction: -ffp-contract=off),
// so each ISA's clone gives sample_time_us's values, four or eight at once.
// Where the rate is a power of two (every FGM rate), i / rate is i times its
// exact inverse, bit for bit, and a multiplication is a tenth of a division.
// REQUIRES: i0 + n < 2^31 (a frame's samples: its blobs are under 1 GB).
template <bool kPowerOfTwo>
void sample_times_body(double start_time, double sample_rate, double inverse, uint32_t i0, uint32_t n, double* out) {
  for (uint32_t k = 0; k < n; ++k) {
    const double i = static_cast<double>(static_cast<int32_t>(i0 + k));
    out[k] = round_half_away_exact((start_time + (kPowerOfTwo ? i * inverse : i / sample_rate)) * 1e6);
  }
}

#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__) && !defined(FGMCAL_NO_CLONES)
__attribute__((target_clones("avx512f", "avx2", "default")))
#endif
void sample_times_us(double start_time, double sample_rate, uint32_t i0, uint32_t n, double* out) {
  int exponent = 0;
  const double inverse = 1.0 / sample_rate;  // exact for a power of two unless it over- or underflows
  if (std::frexp(sample_rate, &exponent) == 0.5 && std::isfinite(inverse) && inverse != 0) {
    sample_times_body<true>(start_time, sample_rate, inverse, i0, n, out);
  } else {
    sample_times_body<false>(start_time, sample_rate, 0.0, i0, n, out);
  }
}

}  // namespace

void HapiTimeFormatter::format_samples(double start_time, double sample_rate, uint32_t i0, uint32_t n, char* out,
                                       size_t stride) {
  // As format(), with the times made a block at a time. The second being
  // written is held as bounds in doubles, [first, end): the sample times are
  // integers in doubles, so one comparison pair and a subtraction give the
  // microseconds of most samples, exactly while the bounds are below 2^53 us
  // (year 2255; past it every sample takes the slow path, still right).
  constexpr uint32_t kBlock = 256;
  constexpr int64_t kSaneUs = 9'000'000'000'000'000'000;
  constexpr int64_t kExactUs = int64_t{1} << 53;
  double us_block[kBlock];
  double first = 1, end = 0;  // empty: the next sample takes the slow path
  // second_'s characters 0..15 and 11..18, held where the stores through
  // `out` (a char*, which may alias any member) cannot make the compiler
  // reload them: a time is then three stores from registers, 16 bytes at 0,
  // the clock's 8 at 11 (again) and the fraction's 8 at 19.
  char head[16] = {};
  uint64_t clock = 0;
  for (uint32_t b = 0; b < n; b += kBlock) {
    const uint32_t m_n = std::min(kBlock, n - b);
    sample_times_us(start_time, sample_rate, i0 + b, m_n, us_block);
    for (uint32_t k = 0; k < m_n; ++k, out += stride) {
      const double t = us_block[k];
      unsigned micro;
      if (t >= first && t < end) [[likely]] {
        micro = static_cast<unsigned>(t - first);
      } else {  // another second, or a time too far out for the bounds (NaN fails both tests)
        const int64_t us = to_int64(t);
        if (us < -kSaneUs || us > kSaneUs) {  // beyond year +-290000: the second's bounds would overflow
          format(us, out);
          first = 1, end = 0;
          continue;
        }
        int64_t sec = us / 1'000'000;
        if (us % 1'000'000 < 0) --sec;
        if (sec != sec_) format_second(sec);
        std::memcpy(head, second_, 16);
        std::memcpy(&clock, second_ + 11, 8);
        const int64_t first_us = sec * 1'000'000;
        micro = static_cast<unsigned>(us - first_us);
        const bool exact = first_us > -kExactUs && first_us + 1'000'000 < kExactUs;
        first = exact ? static_cast<double>(first_us) : 1;
        end = exact ? static_cast<double>(first_us + 1'000'000) : 0;
      }
      const uint64_t clock_and_fraction[2] = {clock, fraction_chars(micro)};
      std::memcpy(out, head, 16);
      std::memcpy(out + 11, clock_and_fraction, 16);
    }
  }
}

int64_t sample_time_us(double start_time, double sample_rate, uint32_t i) {
  return round_half_away((start_time + i / sample_rate) * 1e6);
}

}  // namespace fgmcal
