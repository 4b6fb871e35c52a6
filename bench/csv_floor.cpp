// The I/O floor of `fgmcal apply` CSV -> CSV (issue 26 item 1): reads a raw
// CSV (time,b1,b2,b3,... as fgmcal reads it) and writes the calibrated CSV's
// columns time,bx,by,bz,flags,cal_time with the fastest exactly
// round-tripping conversions at hand (std::from_chars, libstdc++ 12's
// fast_float one; std::to_chars, its Ryu one, through fgmcal::write_double;
// fmt 9's Dragonbox digits measured only 7% faster per number here), but
// calibrates nothing: bx..bz are the
// counts times one scale factor (so they have a calibrated value's digits),
// flags 0, cal_time a constant; every other field parsed (a number
// converted, a word compared). Blocks of 4 MiB; with --threads 2 each block's
// lines are parsed and formatted in two halves on two threads, written in order.
//
// usage: csv_floor IN OUT [--threads N]
#include <charconv>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

#include "fgmcal/shortest_double.h"

namespace {

constexpr size_t kBlock = size_t{4} << 20;
constexpr double kScale = 25000.0 / 8388608.0;  // the mission's fixed kr: a calibrated value's digits
constexpr double kCalTime = 1577836800.0;

// What the fields beyond the counts parsed to (kept so the parsing is not optimised away).
thread_local double sink = 0;
thread_local long words = 0;

// Parses every field of each line and writes one output row per line.
// Returns false at a malformed line.
bool convert(std::string_view text, std::string* out) {
  out->clear();
  out->resize(text.size() * 3 + 4096);
  char* p = out->data();
  size_t pos = 0;
  while (pos < text.size()) {
    size_t end = text.find('\n', pos);
    if (end == std::string_view::npos) end = text.size();
    const char* s = text.data() + pos;
    const char* e = text.data() + end;
    pos = end + 1;
    if (s == e) continue;
    double t = 0;
    auto r = std::from_chars(s, e, t);
    if (r.ec != std::errc() || r.ptr == e || *r.ptr != ',') return false;
    int32_t b[3];
    s = r.ptr + 1;
    for (int k = 0; k < 3; ++k) {
      auto q = std::from_chars(s, e, b[k]);
      if (q.ec != std::errc()) return false;
      s = q.ptr + (q.ptr < e ? 1 : 0);
    }
    // The other fields are read as fgmcal reads them: a number converted
    // (an integer, else a double), a word compared.
    while (s < e) {
      const char* f = s;
      while (s < e && *s != ',') ++s;
      if (f < s && ((*f >= '0' && *f <= '9') || *f == '-')) {
        long long iv = 0;
        auto q = std::from_chars(f, s, iv);
        if (q.ptr != s) {
          double dv;
          if (std::from_chars(f, s, dv).ptr != s) return false;
          sink += dv;
        } else {
          sink += static_cast<double>(iv);
        }
      } else {
        words += (s - f == 3 && std::memcmp(f, "fgh", 3) == 0);
      }
      if (s < e) ++s;
    }
    if (static_cast<size_t>(p - out->data()) + 256 > out->size()) {
      const size_t used = static_cast<size_t>(p - out->data());
      out->resize(out->size() * 2);
      p = out->data() + used;
    }
    p = fgmcal::write_double(p, t);
    for (int k = 0; k < 3; ++k) {
      *p++ = ',';
      p = fgmcal::write_double(p, b[k] * kScale);
    }
    std::memcpy(p, ",0,", 3);
    p += 3;
    p = fgmcal::write_double(p, kCalTime);
    *p++ = '\n';
  }
  out->resize(static_cast<size_t>(p - out->data()));
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: csv_floor IN OUT [--threads N]\n");
    return 2;
  }
  const int threads = argc >= 5 && std::string(argv[3]) == "--threads" ? std::atoi(argv[4]) : 1;
  std::FILE* in = std::fopen(argv[1], "rb");
  std::FILE* out = std::fopen(argv[2], "wb");
  if (!in || !out) {
    std::fprintf(stderr, "csv_floor: cannot open %s or %s\n", argv[1], argv[2]);
    return 1;
  }
  std::vector<char> buf(kBlock + (1 << 16));
  size_t have = 0;
  bool header = true;
  std::fputs("time,bx,by,bz,flags,cal_time\n", out);
  std::string outs[2];
  while (true) {
    const size_t got = std::fread(buf.data() + have, 1, kBlock - have, in);
    have += got;
    if (have == 0) break;
    size_t last = std::string_view(buf.data(), have).rfind('\n');
    const size_t take = got == 0 ? have : (last == std::string_view::npos ? 0 : last + 1);
    std::string_view block(buf.data(), take);
    if (header) {
      const size_t nl = block.find('\n');
      block.remove_prefix(nl == std::string_view::npos ? block.size() : nl + 1);
      header = false;
    }
    bool ok[2] = {true, true};
    if (threads >= 2) {
      size_t mid = block.find('\n', block.size() / 2);
      mid = mid == std::string_view::npos ? block.size() : mid + 1;
      std::thread other([&] { ok[1] = convert(block.substr(mid), &outs[1]); });
      ok[0] = convert(block.substr(0, mid), &outs[0]);
      other.join();
      std::fwrite(outs[0].data(), 1, outs[0].size(), out);
      std::fwrite(outs[1].data(), 1, outs[1].size(), out);
    } else {
      ok[0] = convert(block, &outs[0]);
      std::fwrite(outs[0].data(), 1, outs[0].size(), out);
    }
    if (!ok[0] || !ok[1]) {
      std::fprintf(stderr, "csv_floor: malformed line\n");
      return 1;
    }
    std::memmove(buf.data(), buf.data() + take, have - take);
    have -= take;
    if (got == 0) break;
  }
  return std::fclose(out) == 0 ? 0 : 1;
}
