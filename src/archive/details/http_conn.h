// The internals of HttpServer (http_server.h) shared by its I/O loop
// (http_server.cpp) and its workers (http_response.cpp).
#pragma once

#include <sys/socket.h>
#include <sys/uio.h>

#include <chrono>
#include <condition_variable>
#include <deque>
#include <functional>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "details/http_server.h"

namespace fgmcal::details {

using HttpClock = std::chrono::steady_clock;

// How a response is being written: the limits on a slow reader
// (HttpLimits::write_timeout_s without progress, min_rate over each window
// of that length, max_stream_s in all).
struct HttpPace {
  HttpClock::time_point start, progress, window_start;
  uint64_t window_bytes = 0;
  void begin(HttpClock::time_point now) {
    start = progress = window_start = now;
    window_bytes = 0;
  }
};

// False once the response has run longer than max_stream_s, or was slower
// than min_rate over the last window.
bool pace_ok(HttpPace& p, const HttpLimits& limits, HttpClock::time_point now);

// One client connection and what has arrived of its request.
struct HttpConn {
  int fd = -1;
  std::string peer;      // address
  std::string peer_key;  // what the per-peer limit counts: the address, or an IPv6 address's /64
  int peer_port = 0;
  std::string in;  // bytes received and not yet consumed
  HttpClock::time_point deadline;
  bool idle = true;  // nothing of a request yet (keep-alive wait)
  // Refused (431, 400, 413): the answer is sent and our side shut; what the
  // client still sends is read and dropped for a moment, so the close does
  // not reset the connection before the client has read the answer.
  bool draining = false;
  // The client has shut its side: what it sent is still answered, in order,
  // then the connection is closed.
  bool eof = false;
  // An in-memory response not yet written: the I/O thread writes it, so a
  // slow reader of the live page holds no worker.
  std::string out;
  size_t out_at = 0;
  bool close_after = false;  // the connection closes when `out` is written
  HttpPace pace;
  bool writing() const { return out_at < out.size(); }
};

// Where a response goes: to the socket under the write limits (a stream,
// written by its worker), or into `buffer` (an in-memory body: the
// connection's `out`).
struct HttpOut {
  int fd = -1;
  std::string* buffer = nullptr;
  const HttpLimits* limits = nullptr;
  HttpPace* pace = nullptr;
};
// The pieces in order with as few calls as the kernel allows; false on an
// error or a write limit passed.
bool out_pieces(HttpOut& o, iovec* v, int n);
bool out_all(HttpOut& o, const char* p, size_t n);
// A response cut at a write limit is reset, not closed: what the kernel
// still holds for the client (megabytes on loopback) would otherwise go on
// trickling out, and the client would not learn of the cut until it had read it all.
void reset_on_close(int fd);

// A stream's socket blocking with a 1 s send timeout (on), or back to the
// I/O thread's non-blocking (off).
void stream_mode(int fd, bool on);

// Writes what the socket takes of c.out now. Returns 1 when all is written,
// 0 while some remains, -1 on an error or a write limit passed.
int flush_out(HttpConn& c, const HttpLimits& limits);

// A parsed request head: where its body ends in HttpConn::in.
struct HttpHead {
  httplib::Request req;
  size_t consumed = 0;  // header + body bytes
  bool keep_alive = true;
};

// The longest request line taken (a longer one: 414).
constexpr size_t kMaxRequestLine = 8192;

// Parses a whole request at the start of `in`. Returns 0 when more bytes are
// needed, 1 when `head` is filled, -1 for a malformed request (400), -2 for
// a body too long (413), -3 for a request line too long (414).
int parse_request(const std::string& in, HttpHead* head);

// -3 when the request line at the start of `in` is already too long, 1 when
// it is whole, 0 when more bytes are needed.
int request_line_state(const std::string& in);

// The worker's side: answers `head` on `c.fd` with `handler`. Returns true iff
// the connection may be kept open for another request.
bool answer(HttpConn& c, HttpHead& head, const HttpServer::Handler& handler, const HttpLimits& limits,
            HttpCounters& counters);

// RFC 9110 section 15's reason phrase for a status this server sends ("Status" for another).
const char* reason_phrase(int status);

// A canned response (431, 503, 400, 413) written without waiting; the caller closes.
void send_canned(int fd, int status, const char* reason, const std::string& extra_headers);
// The canned 503 with Retry-After.
void send_busy(int fd, int retry_after_s);

// Whether the client reset the connection (POLLERR, POLLHUP: both ways shut).
// A client that only closed its side (FIN) cannot be told from one that
// half-closed after its request, which is answered (RFC 9112 9.6): false.
bool peer_reset(int fd);

// The listening socket (port 0: any free one): its fd and the port bound.
Status bind_listener(const std::string& address, int port, int* fd, int* bound_port);

// Lowers limits.max_connections to what the descriptor limit leaves, and says so.
void cap_connections(HttpLimits& limits);

// A peer's address as text, its port, and `limit_key`: what the per-peer
// limit counts it under.
std::string peer_address(const sockaddr_storage& sa, int* port, std::string* limit_key);

// What report_refusals last said.
struct HttpReport {
  HttpClock::time_point last = HttpClock::now() - std::chrono::hours(1);
  uint64_t seen[8] = {};
};
// At most every 10 s, a line through `log` saying what was refused since the last one.
void report_refusals(const HttpCounters& c, HttpReport& r, const std::function<void(const std::string&)>& log,
                     HttpClock::time_point now);

// A fixed pool of threads running queued tasks, optionally niced, with at
// most `max_queued` waiting.
class TaskPool {
 public:
  TaskPool(size_t n, int nice, size_t max_queued);
  ~TaskPool();
  // False (and `task` dropped unrun) when the queue is full.
  bool post(std::function<void()> task);
  void shutdown();

 private:
  std::mutex mu_;
  std::condition_variable cv_;
  std::deque<std::function<void()>> tasks_;  // guarded by mu_
  bool stop_ = false;                        // guarded by mu_
  size_t max_queued_;
  std::vector<std::thread> threads_;
};

}  // namespace fgmcal::details
