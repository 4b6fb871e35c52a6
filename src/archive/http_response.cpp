// HttpServer's workers: a parsed request through the handler, the response
// written by hand (status line with the handler's reason), and the pools.
#include <sys/resource.h>
#include <sys/socket.h>
#include <sys/uio.h>
#include <unistd.h>
#include <zlib.h>

#include <cerrno>
#include <cstring>

#include "details/http_conn.h"

namespace fgmcal::details {
namespace {

// Writes all of [p, p + n); false on an error or the write timeout (SO_SNDTIMEO).
bool send_all(int fd, const char* p, size_t n) {
  while (n > 0) {
    const ssize_t w = ::send(fd, p, n, MSG_NOSIGNAL);
    if (w < 0) {
      if (errno == EINTR) continue;
      return false;
    }
    p += w;
    n -= static_cast<size_t>(w);
  }
  return true;
}

// Writes the pieces in order with as few calls as the kernel allows (one
// for a chunk's size line, data and CRLF: three sends were three wake-ups
// of the reader); false on an error or the write timeout.
bool send_pieces(int fd, iovec* v, int n) {
  while (n > 0) {
    msghdr m{};
    m.msg_iov = v;
    m.msg_iovlen = static_cast<size_t>(n);
    ssize_t w = ::sendmsg(fd, &m, MSG_NOSIGNAL);
    if (w < 0) {
      if (errno == EINTR) continue;
      return false;
    }
    while (n > 0 && static_cast<size_t>(w) >= v->iov_len) {
      w -= static_cast<ssize_t>(v->iov_len);
      ++v;
      --n;
    }
    if (n > 0) {
      v->iov_base = static_cast<char*>(v->iov_base) + w;
      v->iov_len -= static_cast<size_t>(w);
    }
  }
  return true;
}

// RFC 9110 section 15's reason phrases for the statuses this server sends.
const char* reason_for(int status) {
  switch (status) {
    case 200:
      return "OK";
    case 204:
      return "No Content";
    case 206:
      return "Partial Content";
    case 301:
      return "Moved Permanently";
    case 302:
      return "Found";
    case 304:
      return "Not Modified";
    case 400:
      return "Bad Request";
    case 404:
      return "Not Found";
    case 405:
      return "Method Not Allowed";
    case 412:
      return "Precondition Failed";
    case 413:
      return "Content Too Large";
    case 416:
      return "Range Not Satisfiable";
    case 431:
      return "Request Header Fields Too Large";
    case 500:
      return "Internal Server Error";
    case 503:
      return "Service Unavailable";
    default:
      return "Status";
  }
}

// A gzip stream (RFC 1952) written through `out` as it is produced, for a
// client that accepts it (what cpp-httplib's server did for text bodies).
class GzipOut {
 public:
  explicit GzipOut(std::function<bool(const char*, size_t)> out) : out_(std::move(out)) {
    ok_ = deflateInit2(&z_, 6, Z_DEFLATED, 16 + MAX_WBITS, 8, Z_DEFAULT_STRATEGY) == Z_OK;
  }
  ~GzipOut() { deflateEnd(&z_); }
  bool write(const char* p, size_t n, bool finish) {
    if (!ok_) return false;
    z_.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(p));
    z_.avail_in = static_cast<uInt>(n);
    int rc = Z_OK;
    do {
      z_.next_out = buf_;
      z_.avail_out = sizeof buf_;
      rc = deflate(&z_, finish ? Z_FINISH : Z_NO_FLUSH);
      const size_t have = sizeof buf_ - z_.avail_out;
      if (have > 0 && !out_(reinterpret_cast<const char*>(buf_), have)) return ok_ = false;
    } while (z_.avail_out == 0 || (finish && rc != Z_STREAM_END));
    return ok_;
  }

 private:
  std::function<bool(const char*, size_t)> out_;
  z_stream z_{};
  Bytef buf_[16384];
  bool ok_ = false;
};

bool wants_gzip(const httplib::Request& req, const httplib::Response& res) {
  const std::string ae = req.get_header_value("Accept-Encoding");
  if (ae.find("gzip") == std::string::npos) return false;
  const std::string ct = res.get_header_value("Content-Type");
  return ct.rfind("text/", 0) == 0 || ct.rfind("application/json", 0) == 0 ||
         ct.rfind("application/javascript", 0) == 0;
}

std::string lower(std::string s) {
  for (char& ch : s) ch = static_cast<char>(ch >= 'A' && ch <= 'Z' ? ch - 'A' + 'a' : ch);
  return s;
}

// A sized provider's body, straight to the socket. The provider is called
// once and writes the whole body (calling it again would restart a data
// stream, not continue it). One that stops short of its length (an error
// after the stream began) or would pass it fails the response: the
// connection is closed, which is how the client learns the body is incomplete.
bool send_sized(int fd, httplib::Response& res) {
  const size_t length = res.content_length_;
  size_t sent = 0;
  bool ok = true;
  httplib::DataSink sink;
  sink.write = [&](const char* d, size_t n) {
    ok = ok && n <= length - sent && send_all(fd, d, n);
    if (ok) sent += n;
    return ok;
  };
  sink.done = [] {};
  sink.is_writable = [&] { return ok; };
  if (!res.content_provider_(0, length, sink)) ok = false;
  res.content_provider_success_ = ok && sent == length;
  return res.content_provider_success_;
}

}  // namespace

int parse_request(const std::string& in, HttpHead* head) {
  const size_t end = in.find("\r\n\r\n");
  if (end == std::string::npos) return 0;
  httplib::Request& r = head->req;
  const size_t line_end = in.find("\r\n");
  const std::string line = in.substr(0, line_end);
  const size_t s1 = line.find(' '), s2 = line.rfind(' ');
  if (s1 == std::string::npos || s2 <= s1) return -1;
  r.method = line.substr(0, s1);
  r.target = line.substr(s1 + 1, s2 - s1 - 1);
  r.version = line.substr(s2 + 1);
  if (r.version != "HTTP/1.1" && r.version != "HTTP/1.0") return -1;
  if (r.target.empty() || r.target[0] != '/') return -1;
  size_t content_length = 0;
  head->keep_alive = r.version == "HTTP/1.1";
  for (size_t at = line_end + 2; at < end;) {
    const size_t e = in.find("\r\n", at);
    const std::string h = in.substr(at, e - at);
    at = e + 2;
    const size_t colon = h.find(':');
    if (colon == std::string::npos || colon == 0) return -1;
    std::string key = h.substr(0, colon), val = h.substr(colon + 1);
    const size_t a = val.find_first_not_of(" \t"), b = val.find_last_not_of(" \t");
    val = a == std::string::npos ? std::string() : val.substr(a, b - a + 1);
    const std::string k = lower(key);
    if (k == "content-length") {
      char* stop = nullptr;
      const unsigned long long n = std::strtoull(val.c_str(), &stop, 10);
      if (!stop || *stop != '\0' || val.empty()) return -1;
      if (n > 65536) return -2;
      content_length = static_cast<size_t>(n);
    } else if (k == "transfer-encoding") {
      return -2;  // HAPI takes no request body
    } else if (k == "connection") {
      const std::string v = lower(val);
      if (v.find("close") != std::string::npos) head->keep_alive = false;
      if (v.find("keep-alive") != std::string::npos) head->keep_alive = true;
    }
    r.headers.emplace(std::move(key), std::move(val));
  }
  if (in.size() < end + 4 + content_length) return 0;
  r.body = in.substr(end + 4, content_length);
  head->consumed = end + 4 + content_length;
  const size_t q = r.target.find('?');
  r.path = httplib::detail::decode_url(r.target.substr(0, q), false);
  if (q != std::string::npos) httplib::detail::parse_query_text(r.target.substr(q + 1), r.params);
  return 1;
}

void send_canned(int fd, int status, const char* reason, const std::string& extra_headers) {
  const std::string body = std::to_string(status) + " " + reason + "\n";
  const std::string out =
      "HTTP/1.1 " + std::to_string(status) + " " + reason +
      "\r\nContent-Type: text/plain\r\nConnection: close\r\nContent-Length: " + std::to_string(body.size()) + "\r\n" +
      extra_headers + "\r\n" + body;
  (void)::send(fd, out.data(), out.size(), MSG_NOSIGNAL | MSG_DONTWAIT);
}

bool answer(HttpConn& c, HttpHead& head, const HttpServer::Handler& handler, const HttpLimits& limits,
            HttpCounters& counters) {
  httplib::Request& req = head.req;
  req.remote_addr = c.peer;
  req.remote_port = c.peer_port;
  httplib::Response res;
  res.status = 200;
  handler(req, res);
  counters.requests.fetch_add(1, std::memory_order_relaxed);
  const bool head_only = req.method == "HEAD";
  // A provider is chunked, or sized (set_content_provider with a length:
  // its body is written as it comes, in one call, and must come to that length).
  const bool provided = static_cast<bool>(res.content_provider_);
  const bool chunked = provided && res.is_chunked_content_provider_;
  const bool has_body = res.status != 204 && res.status != 304 && !(res.status >= 100 && res.status < 200);
  // A sized body goes as it is (its length is the one announced).
  const bool gz = has_body && !(provided && !chunked) && wants_gzip(req, res);
  std::string out = "HTTP/1.1 " + std::to_string(res.status) + " " +
                    (res.reason.empty() ? std::string(reason_for(res.status)) : res.reason) + "\r\n";
  for (const auto& [k, v] : res.headers) out += k + ": " + v + "\r\n";
  if (gz) out += "Content-Encoding: gzip\r\nVary: Accept-Encoding\r\n";
  // A gzip'ed body's length is known only at its end: chunked too. A HEAD
  // request is told what its GET would be sent as (RFC 9110 section 9.3.2).
  const bool send_chunked = (chunked || gz) && !head_only;
  if (chunked || gz)
    out += "Transfer-Encoding: chunked\r\n";
  else if (has_body && !chunked && !res.has_header("Content-Length"))
    out += "Content-Length: " + std::to_string(provided ? res.content_length_ : res.body.size()) + "\r\n";
  out += head.keep_alive ? "Connection: keep-alive\r\n\r\n" : "Connection: close\r\n\r\n";
  timeval tv{limits.write_timeout_s, 0};
  (void)::setsockopt(c.fd, SOL_SOCKET, SO_SNDTIMEO, &tv, sizeof tv);
  bool ok = send_all(c.fd, out.data(), out.size());
  if (!ok || head_only || !has_body) return ok && head.keep_alive;
  if (!send_chunked && provided) return send_sized(c.fd, res) && head.keep_alive;
  if (!send_chunked) return send_all(c.fd, res.body.data(), res.body.size()) && head.keep_alive;
  const auto chunk = [&](const char* d, size_t n) {
    if (!ok || n == 0) return ok;
    char size_line[32];
    const int len = std::snprintf(size_line, sizeof size_line, "%zx\r\n", n);
    char crlf[2] = {'\r', '\n'};
    iovec v[3] = {{size_line, static_cast<size_t>(len)}, {const_cast<char*>(d), n}, {crlf, 2}};
    ok = send_pieces(c.fd, v, 3);
    return ok;
  };
  GzipOut zip(chunk);
  const auto body = [&](const char* d, size_t n) { return gz ? zip.write(d, n, false) : chunk(d, n); };
  if (chunked) {
    bool done = false;
    httplib::DataSink sink;
    sink.write = [&](const char* d, size_t n) { return ok && body(d, n); };
    sink.done = [&] { done = true; };
    sink.is_writable = [&] { return ok; };
    for (size_t offset = 0; ok && !done; ++offset)
      if (!res.content_provider_(offset, 0, sink)) ok = false;
  } else {
    ok = body(res.body.data(), res.body.size());
  }
  if (ok && gz) ok = zip.write(nullptr, 0, true);
  if (ok) ok = send_all(c.fd, "0\r\n\r\n", 5);
  res.content_provider_success_ = ok;
  return ok && head.keep_alive;
}

TaskPool::TaskPool(size_t n, int nice) {
  for (size_t i = 0; i < n; ++i) {
    threads_.emplace_back([this, nice] {
      if (nice) (void)::setpriority(PRIO_PROCESS, static_cast<id_t>(::gettid()), nice);
      while (true) {
        std::function<void()> task;
        {
          std::unique_lock lk(mu_);
          cv_.wait(lk, [&] { return stop_ || !tasks_.empty(); });
          if (tasks_.empty()) return;  // stopping, nothing left
          task = std::move(tasks_.front());
          tasks_.pop_front();
        }
        task();
      }
    });
  }
}

TaskPool::~TaskPool() {
  shutdown();
}

void TaskPool::post(std::function<void()> task) {
  {
    std::lock_guard lk(mu_);
    tasks_.push_back(std::move(task));
  }
  cv_.notify_one();
}

void TaskPool::shutdown() {
  {
    std::lock_guard lk(mu_);
    stop_ = true;
  }
  cv_.notify_all();
  for (std::thread& t : threads_)
    if (t.joinable()) t.join();
  threads_.clear();
}

}  // namespace fgmcal::details
