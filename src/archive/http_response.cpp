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

// Whether a header name or value, or the reason, could end the line it is on
// (CR, LF) or stop a C reader of it (NUL): such a response is never sent.
bool unsafe(const std::string& s) {
  return s.find_first_of(std::string_view("\r\n\0", 3)) != std::string::npos;
}

bool headers_safe(const httplib::Response& res) {
  if (unsafe(res.reason)) return false;
  for (const auto& [k, v] : res.headers)
    if (k.empty() || unsafe(k) || k.find_first_of(" \t:") != std::string::npos || unsafe(v)) return false;
  return true;
}

// A sized provider's body, straight to the socket. The provider is called
// once and writes the whole body (calling it again would restart a data
// stream, not continue it). One that stops short of its length (an error
// after the stream began) or would pass it fails the response: the
// connection is closed, which is how the client learns the body is incomplete.
bool send_sized(HttpOut& o, httplib::Response& res) {
  const size_t length = res.content_length_;
  size_t sent = 0;
  bool ok = true;
  httplib::DataSink sink;
  sink.write = [&](const char* d, size_t n) {
    ok = ok && n <= length - sent && out_all(o, d, n);
    if (ok) sent += n;
    return ok;
  };
  sink.done = [] {};
  sink.is_writable = [&] { return ok; };
  if (!res.content_provider_(0, length, sink)) ok = false;
  res.content_provider_success_ = ok && sent == length;
  return res.content_provider_success_;
}

// The body after the head: sized, whole, chunked or until the close; false
// on an error or a write limit passed.
bool write_body(HttpOut& o, httplib::Response& res, bool no_body, bool gz, bool until_close) {
  const bool provided = static_cast<bool>(res.content_provider_);
  const bool chunked = provided && res.is_chunked_content_provider_;
  const bool send_chunked = chunked || gz;
  bool ok = true;
  if (no_body) return true;
  if (!send_chunked && provided) return send_sized(o, res);
  if (!send_chunked) return out_all(o, res.body.data(), res.body.size());
  const auto chunk = [&](const char* d, size_t n) {
    if (!ok || n == 0) return ok;
    if (until_close) return ok = out_all(o, d, n);
    char size_line[32];
    const int len = std::snprintf(size_line, sizeof size_line, "%zx\r\n", n);
    char crlf[2] = {'\r', '\n'};
    iovec v[3] = {{size_line, static_cast<size_t>(len)}, {const_cast<char*>(d), n}, {crlf, 2}};
    ok = out_pieces(o, v, 3);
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
  if (ok && !until_close) ok = out_all(o, "0\r\n\r\n", 5);
  res.content_provider_success_ = ok;
  return ok;
}

}  // namespace

// RFC 9110 section 15's reason phrases for the statuses this server sends.
const char* reason_phrase(int status) {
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
    case 414:
      return "URI Too Long";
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

void send_canned(int fd, int status, const char* reason, const std::string& extra_headers) {
  const std::string body = std::to_string(status) + " " + reason + "\n";
  const std::string out =
      "HTTP/1.1 " + std::to_string(status) + " " + reason +
      "\r\nContent-Type: text/plain\r\nConnection: close\r\nContent-Length: " + std::to_string(body.size()) + "\r\n" +
      extra_headers + "\r\n" + body;
  (void)::send(fd, out.data(), out.size(), MSG_NOSIGNAL | MSG_DONTWAIT);
}

void send_busy(int fd, int retry_after_s) {
  send_canned(fd, 503, "Service Unavailable", "Retry-After: " + std::to_string(retry_after_s) + "\r\n");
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
  if (!headers_safe(res)) {  // a bug of ours; the owner logs the count
    counters.unsafe_headers.fetch_add(1, std::memory_order_relaxed);
    res = httplib::Response();
    res.status = 500;
    res.set_content("500 Internal Server Error\n", "text/plain");
  }
  // RFC 9112 section 6.1: never chunked to HTTP/1.0; its bodies of unknown
  // length end at the close instead.
  const bool http10 = req.version == "HTTP/1.0";
  const bool head_only = req.method == "HEAD";
  // A provider is chunked, or sized (set_content_provider with a length:
  // its body is written as it comes, in one call, and must come to that length).
  const bool provided = static_cast<bool>(res.content_provider_);
  const bool chunked = provided && res.is_chunked_content_provider_;
  const bool has_body = res.status != 204 && res.status != 304 && !(res.status >= 100 && res.status < 200);
  // A sized body goes as it is (its length is the one announced).
  const bool gz = has_body && !(provided && !chunked) && wants_gzip(req, res);
  std::string out = "HTTP/1.1 " + std::to_string(res.status) + " " +
                    (res.reason.empty() ? std::string(reason_phrase(res.status)) : res.reason) + "\r\n";
  for (const auto& [k, v] : res.headers) out += k + ": " + v + "\r\n";
  if (gz) out += "Content-Encoding: gzip\r\nVary: Accept-Encoding\r\n";
  // A gzip'ed body's length is known only at its end: chunked too. A HEAD
  // request is told what its GET would be sent as (RFC 9110 section 9.3.2).
  const bool until_close = (chunked || gz) && http10;
  if (until_close)
    head.keep_alive = false;
  else if (chunked || gz)
    out += "Transfer-Encoding: chunked\r\n";
  else if (has_body && !chunked && !res.has_header("Content-Length"))
    out += "Content-Length: " + std::to_string(provided ? res.content_length_ : res.body.size()) + "\r\n";
  out += head.keep_alive ? "Connection: keep-alive\r\n\r\n" : "Connection: close\r\n\r\n";
  // An in-memory response is put together whole and written by the I/O
  // thread when the socket cannot take it at once; a stream is written here.
  c.pace.begin(HttpClock::now());
  c.out.clear();
  c.out_at = 0;
  HttpOut o{c.fd, provided ? nullptr : &c.out, &limits, &c.pace};
  if (provided) stream_mode(c.fd, true);
  bool ok = out_all(o, out.data(), out.size()) && write_body(o, res, head_only || !has_body, gz, until_close);
  if (provided) stream_mode(c.fd, false);
  if (!provided && ok) ok = flush_out(c, limits) >= 0;
  if (!ok) {
    counters.write_limits.fetch_add(1, std::memory_order_relaxed);
    c.out.clear();
  }
  return ok && head.keep_alive;
}

TaskPool::TaskPool(size_t n, int nice, size_t max_queued) : max_queued_(max_queued) {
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

bool TaskPool::post(std::function<void()> task) {
  {
    std::lock_guard lk(mu_);
    if (tasks_.size() >= max_queued_) return false;
    tasks_.push_back(std::move(task));
  }
  cv_.notify_one();
  return true;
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
