// HttpServer: the HAPI server's HTTP/1.1 front end (issue 28), in place of
// cpp-httplib's thread-per-connection server, where an idle keep-alive or a
// slow client held a request thread and a few of them starved everyone.
//
// One I/O thread owns every connection while it has no whole request: it
// reads with poll(), with a deadline for the header (header_timeout_ms from
// the connection's first byte, or idle_timeout_ms for an idle keep-alive
// connection), a limit on the header's size (431) and on connections, total
// and per peer address (503 with Retry-After). A connection costs a thread
// only once its whole request has arrived: it then goes to one of two pools,
// metadata (everything but /hapi/data: never queued behind data streams) or
// data (its threads at nice +10, under ingest), which answers through the
// handler (cpp-httplib's Request/Response types, so the endpoints are
// unchanged) and writes the response itself: the status line carries the
// Response's reason when set (HAPI's "HAPI 1201 ..."), which cpp-httplib's
// own server drops. Keep-alive connections go back to the I/O thread, and
// so does the rest of an in-memory response the socket cannot take at once
// (a slow reader of the live page holds no worker); a stream is written by
// its worker under the write limits (http_write.cpp). Requests are parsed
// strictly (http_parse.cpp, issue 38: no request smuggling, no CR/LF/NUL
// reaching a header), pipelined ones answered in order, and each pool's
// queue is bounded (503). libmicrohttpd was not taken: MHD_queue_response
// writes its own reason phrase, and HAPI's status belongs in it.
// Each refusal is counted; the owner logs them (rate-limited).
// Thread-safety: start/stop from one owner thread; counters from any thread.
#pragma once

#include <httplib.h>

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>

#include "fgmcal/status.h"

namespace fgmcal::details {

struct HttpLimits {
  size_t max_header_bytes = 16384;
  int header_timeout_ms = 10000;
  int idle_timeout_ms = 5000;
  size_t max_connections = 1024;
  size_t max_per_peer = 256;
  int write_timeout_s = 30;  // a response that makes no progress this long is ended
  size_t min_rate = 0;       // bytes/s over each write_timeout_s window (0: none)
  int max_stream_s = 0;      // the longest a response may take (0: none)
  size_t max_queued = 256;   // requests waiting for each pool; beyond: 503
  int retry_after_s = 2;
  size_t data_threads = 32;
  size_t metadata_threads = 4;
  std::function<void(const std::string&)> log;  // refusals, at most once per 10 s
};

struct HttpCounters {
  std::atomic<uint64_t> requests{0}, refused_capacity{0}, header_too_large{0}, header_timeouts{0}, idle_closed{0},
      bad_requests{0}, unsafe_headers{0}, write_limits{0}, queue_full{0},
      abandoned{0};  // requests not run: their client reset the connection while they waited
};

class HttpServer {
 public:
  using Handler = std::function<void(const httplib::Request&, httplib::Response&)>;
  // `heavy(req)`: the request goes to the data pool.
  HttpServer(HttpLimits limits, Handler handler, std::function<bool(const httplib::Request&)> heavy);
  ~HttpServer();
  // Binds (port 0: any free port) and starts the threads.
  Status start(const std::string& address, int port);
  void stop();
  int port() const { return port_; }
  const HttpCounters& counters() const { return counters_; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  HttpCounters counters_;
  int port_ = 0;
};

}  // namespace fgmcal::details
