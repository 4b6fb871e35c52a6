// The internals of HttpServer (http_server.h) shared by its I/O loop
// (http_server.cpp) and its workers (http_response.cpp).
#pragma once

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

// One client connection and what has arrived of its request.
struct HttpConn {
  int fd = -1;
  std::string peer;  // address, for the per-peer limit
  int peer_port = 0;
  std::string in;  // bytes received and not yet consumed
  HttpClock::time_point deadline;
  bool idle = true;  // nothing of a request yet (keep-alive wait)
  // Refused (431, 400, 413): the answer is sent and our side shut; what the
  // client still sends is read and dropped for a moment, so the close does
  // not reset the connection before the client has read the answer.
  bool draining = false;
};

// A parsed request head: where its body ends in HttpConn::in.
struct HttpHead {
  httplib::Request req;
  size_t consumed = 0;  // header + body bytes
  bool keep_alive = true;
};

// Parses a whole request at the start of `in`. Returns 0 when more bytes are
// needed, 1 when `head` is filled, -1 for a malformed request, -2 for a body
// too long (413).
int parse_request(const std::string& in, HttpHead* head);

// The worker's side: answers `head` on `c.fd` with `handler`. Returns true iff
// the connection may be kept open for another request.
bool answer(HttpConn& c, HttpHead& head, const HttpServer::Handler& handler, const HttpLimits& limits,
            HttpCounters& counters);

// A canned response (431, 503, 400, 413) written without waiting; the caller closes.
void send_canned(int fd, int status, const char* reason, const std::string& extra_headers);

// A fixed pool of threads running queued tasks, optionally niced.
class TaskPool {
 public:
  TaskPool(size_t n, int nice);
  ~TaskPool();
  void post(std::function<void()> task);
  void shutdown();

 private:
  std::mutex mu_;
  std::condition_variable cv_;
  std::deque<std::function<void()>> tasks_;  // guarded by mu_
  bool stop_ = false;                        // guarded by mu_
  std::vector<std::thread> threads_;
};

}  // namespace fgmcal::details
