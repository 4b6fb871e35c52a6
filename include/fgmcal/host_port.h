// ADDRESS:PORT as the programs take it (fgmcald --metrics, fgm-archive
// --http): the last ':' splits, brackets around an IPv6 address are dropped,
// the port is 0..65535 (0 = any free port). One parser for both programs.
// Thread-safety: pure.
#pragma once

#include <charconv>
#include <string>
#include <string_view>

namespace fgmcal {

// Returns true iff `s` is ADDRESS:PORT with a non-empty address, setting
// *host and *port; leaves them unchanged otherwise.
inline bool parse_host_port(std::string_view s, std::string* host, int* port) {
  const size_t colon = s.rfind(':');
  if (colon == std::string_view::npos || colon == 0 || colon + 1 == s.size()) return false;
  std::string_view h = s.substr(0, colon), p = s.substr(colon + 1);
  int v = -1;
  const auto [end, ec] = std::from_chars(p.data(), p.data() + p.size(), v);
  if (ec != std::errc() || end != p.data() + p.size() || v < 0 || v > 65535) return false;
  if (h.size() > 2 && h.front() == '[' && h.back() == ']') h = h.substr(1, h.size() - 2);
  *host = std::string(h);
  *port = v;
  return true;
}

}  // namespace fgmcal
