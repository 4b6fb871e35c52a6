// HttpServer's request parser (details/http_conn.h), strict where RFC 9112
// lets a server be (issue 38): a lax parser and a proxy in front that
// disagree about where a request ends let one client's bytes be read as
// another's request (request smuggling). So: CRLF line ends only, no space
// before a colon, no obs-fold, no control character in a name or value,
// Content-Length as digits only and never two different ones, exactly one
// non-empty Host in HTTP/1.1, and no control character in the decoded path
// (which a redirect's Location is built from).
#include <cstring>

#include "details/http_conn.h"

namespace fgmcal::details {
namespace {

// RFC 9110 section 5.6.2's tchar.
bool is_tchar(unsigned char ch) {
  return (ch >= '0' && ch <= '9') || (ch >= 'a' && ch <= 'z') || (ch >= 'A' && ch <= 'Z') ||
         (ch != 0 && std::strchr("!#$%&'*+-.^_`|~", ch) != nullptr);
}

bool is_token(const std::string& s) {
  if (s.empty()) return false;
  for (unsigned char ch : s)
    if (!is_tchar(ch)) return false;
  return true;
}

// A control character other than HT (section 5.5: never in a field value).
bool has_ctl(const std::string& s, bool allow_tab) {
  for (unsigned char ch : s)
    if ((ch < 0x20 && !(allow_tab && ch == '\t')) || ch == 0x7f) return true;
  return false;
}

std::string lower(std::string s) {
  for (char& ch : s) ch = static_cast<char>(ch >= 'A' && ch <= 'Z' ? ch - 'A' + 'a' : ch);
  return s;
}

// Section 3.2.2: an absolute-form target ("http://host/path?q") to its
// origin form ("/path?q"); the authority is not checked (one server, any
// name). Returns false for one that is neither.
bool origin_form(std::string& target) {
  if (!target.empty() && target[0] == '/') return true;
  const std::string t = lower(target.substr(0, 8));
  const size_t scheme = t.rfind("http://", 0) == 0 ? 7 : t.rfind("https://", 0) == 0 ? 8 : 0;
  if (scheme == 0) return false;
  const size_t slash = target.find_first_of("/?", scheme);
  if (slash == scheme) return false;  // no authority
  std::string origin = "/";           // "http://host" and "http://host?q" have the root's path
  if (slash != std::string::npos) {
    if (target[slash] == '/') origin.clear();
    origin.append(target, slash, std::string::npos);
  }
  target = std::move(origin);
  return true;
}

// The request line: method SP target SP version, each exactly one space apart.
int parse_request_line(const std::string& line, httplib::Request& r) {
  const size_t s1 = line.find(' ');
  if (s1 == std::string::npos) return -1;
  const size_t s2 = line.find(' ', s1 + 1);
  if (s2 == std::string::npos || line.find(' ', s2 + 1) != std::string::npos) return -1;
  r.method = line.substr(0, s1);
  r.target = line.substr(s1 + 1, s2 - s1 - 1);
  r.version = line.substr(s2 + 1);
  if (!is_token(r.method) || r.target.empty() || has_ctl(r.target, false)) return -1;
  if (r.version != "HTTP/1.1" && r.version != "HTTP/1.0") return -1;
  return origin_form(r.target) ? 1 : -1;
}

}  // namespace

int request_line_state(const std::string& in) {
  const size_t eol = in.find('\n');
  if (eol == std::string::npos) return in.size() > kMaxRequestLine ? -3 : 0;
  return eol > kMaxRequestLine ? -3 : 1;
}

int parse_request(const std::string& in, HttpHead* head) {
  if (request_line_state(in) == -3) return -3;
  // A bare LF or CR anywhere in the head refuses it: where the head ends is
  // then decided by CRLF alone, as any proxy in front would decide it.
  const size_t end = in.find("\r\n\r\n");
  const size_t scan = end == std::string::npos ? in.size() : end + 4;
  for (size_t i = 0; i < scan; ++i) {
    if (in[i] == '\n' && (i == 0 || in[i - 1] != '\r')) return -1;
    if (in[i] == '\r' && i + 1 < in.size() && in[i + 1] != '\n') return -1;
  }
  if (end == std::string::npos) return 0;
  httplib::Request& r = head->req;
  const size_t line_end = in.find("\r\n");
  if (parse_request_line(in.substr(0, line_end), r) != 1) return -1;
  size_t content_length = 0;
  bool have_length = false;
  int hosts = 0;
  head->keep_alive = r.version == "HTTP/1.1";
  for (size_t at = line_end + 2; at < end;) {
    const size_t e = in.find("\r\n", at);
    const std::string h = in.substr(at, e - at);
    at = e + 2;
    const size_t colon = h.find(':');
    // No colon, an empty name, a name with a space (before the colon, or an
    // obs-fold line starting with one): all refused.
    if (colon == std::string::npos) return -1;
    std::string key = h.substr(0, colon), val = h.substr(colon + 1);
    if (!is_token(key) || has_ctl(val, true)) return -1;
    const size_t a = val.find_first_not_of(" \t"), b = val.find_last_not_of(" \t");
    val = a == std::string::npos ? std::string() : val.substr(a, b - a + 1);
    const std::string k = lower(key);
    if (k == "content-length") {
      if (val.empty() || val.size() > 18 || val.find_first_not_of("0123456789") != std::string::npos) return -1;
      const size_t n = std::stoull(val);
      if (have_length && n != content_length) return -1;
      if (n > 65536) return -2;
      content_length = n;
      have_length = true;
    } else if (k == "transfer-encoding") {
      return -2;  // HAPI takes no request body
    } else if (k == "host") {
      ++hosts;
      if (val.empty()) return -1;
    } else if (k == "connection") {
      const std::string v = lower(val);
      if (v.find("close") != std::string::npos) head->keep_alive = false;
      if (v.find("keep-alive") != std::string::npos) head->keep_alive = true;
    }
    r.headers.emplace(std::move(key), std::move(val));
  }
  // Section 3.2: exactly one Host in HTTP/1.1; at most one in HTTP/1.0.
  if (hosts > 1 || (hosts == 0 && r.version == "HTTP/1.1")) return -1;
  if (in.size() < end + 4 + content_length) return 0;
  r.body = in.substr(end + 4, content_length);
  head->consumed = end + 4 + content_length;
  const size_t q = r.target.find('?');
  r.path = httplib::detail::decode_url(r.target.substr(0, q), false);
  // A decoded CR, LF or NUL could reach a header (a redirect's Location).
  if (has_ctl(r.path, false)) return -1;
  if (q != std::string::npos) httplib::detail::parse_query_text(r.target.substr(q + 1), r.params);
  return 1;
}

}  // namespace fgmcal::details
