// libFuzzer: fgm-archive's HTTP request parser (issue 38), fed what a client
// may send on one connection, requests parsed one after another as the
// server does with pipelined ones.
#include <cstdint>
#include <string>

#include "details/http_conn.h"

namespace {

bool has_ctl(const std::string& s) {
  for (unsigned char ch : s)
    if (ch < 0x20 || ch == 0x7f) return true;
  return false;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  std::string in(reinterpret_cast<const char*>(data), size);
  for (int n = 0; n < 16 && !in.empty(); ++n) {
    fgmcal::details::HttpHead head;
    const int r = fgmcal::details::parse_request(in, &head);
    if (r < -3 || r > 1) __builtin_trap();
    if (r != 1) break;
    // What the parser guarantees of a request it takes: it consumed bytes
    // that were there, an origin-form target, nothing that could end a
    // header line in the method, target or decoded path.
    const httplib::Request& q = head.req;
    if (head.consumed == 0 || head.consumed > in.size()) __builtin_trap();
    if (q.target.empty() || q.target[0] != '/') __builtin_trap();
    if (q.method.empty() || has_ctl(q.method) || has_ctl(q.target) || has_ctl(q.path)) __builtin_trap();
    if (q.version != "HTTP/1.1" && q.version != "HTTP/1.0") __builtin_trap();
    for (const auto& [k, v] : q.headers)
      if (k.empty() || has_ctl(k) || v.find_first_of(std::string("\r\n\0", 3)) != std::string::npos) __builtin_trap();
    in.erase(0, head.consumed);
  }
  return 0;
}
