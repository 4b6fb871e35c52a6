// HttpServer's I/O thread (http_server.h): accept, read, deadlines, limits,
// and the hand-off of whole requests to the pools.
#include "details/http_server.h"

#include <fcntl.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <list>
#include <map>
#include <memory>
#include <set>

#include "details/http_conn.h"

namespace fgmcal::details {

struct HttpServer::Impl {
  HttpLimits limits;
  Handler handler;
  std::function<bool(const httplib::Request&)> heavy;
  HttpCounters* counters = nullptr;
  int listen_fd = -1;
  // Held for the moment the descriptors run out (EMFILE): closed to accept
  // one connection and answer it 503, then taken again.
  int reserve_fd = -1;
  HttpClock::time_point accept_paused_until{};  // after EMFILE: the listening socket is not polled
  int wake[2] = {-1, -1};                       // workers hand connections back through here
  std::thread io;
  std::atomic<bool> stop{false};
  std::unique_ptr<TaskPool> data_pool, meta_pool;
  // Owned by the I/O thread: the connections waiting for (more of) a request.
  std::list<std::unique_ptr<HttpConn>> reading;
  std::mutex mu;
  std::vector<std::unique_ptr<HttpConn>> returned;  // guarded by mu: back from workers, keep-alive
  std::set<int> busy;                               // guarded by mu: fds a worker holds
  std::map<std::string, size_t> per_peer;           // guarded by mu: open connections per address
  size_t open = 0;                                  // guarded by mu

  void close_conn(std::unique_ptr<HttpConn> c) {
    ::close(c->fd);
    std::lock_guard lk(mu);
    --open;
    if (--per_peer[c->peer_key] == 0) per_peer.erase(c->peer_key);
  }

  void give_back(std::unique_ptr<HttpConn> c, bool keep) {
    {
      std::lock_guard lk(mu);
      busy.erase(c->fd);
    }
    if (c->writing()) {  // the rest of an in-memory response: the I/O thread's
      c->close_after = !keep || (c->eof && c->in.empty());
      c->deadline = c->pace.progress + std::chrono::seconds(limits.write_timeout_s);
    } else if (!keep || (c->eof && c->in.empty())) {
      return close_conn(std::move(c));
    } else {
      rearm(*c);
    }
    {
      std::lock_guard lk(mu);
      returned.push_back(std::move(c));
    }
    const char b = 1;
    (void)::write(wake[1], &b, 1);
  }

  // A connection ready for its next request.
  void rearm(HttpConn& c) {
    c.idle = c.in.empty();
    c.deadline =
        HttpClock::now() + std::chrono::milliseconds(c.idle ? limits.idle_timeout_ms : limits.header_timeout_ms);
  }

  void dispatch(std::unique_ptr<HttpConn> c, HttpHead head) {
    c->in.erase(0, head.consumed);
    {
      std::lock_guard lk(mu);
      busy.insert(c->fd);
    }
    TaskPool& pool = heavy(head.req) ? *data_pool : *meta_pool;
    auto* raw = c.release();
    auto h = std::make_shared<HttpHead>(std::move(head));
    const bool queued = pool.post([this, raw, h] {
      std::unique_ptr<HttpConn> conn(raw);
      if (peer_reset(conn->fd)) {  // reset while it waited: nobody would read the answer
        counters->abandoned.fetch_add(1, std::memory_order_relaxed);
        return give_back(std::move(conn), false);
      }
      bool keep = false;
      try {
        keep = answer(*conn, *h, handler, limits, *counters);
      } catch (...) {  // bad_alloc: this connection fails, the server does not
        keep = false;
      }
      give_back(std::move(conn), keep && !stop.load());
    });
    if (queued) return;
    // A pool's queue is full: told at once, not left waiting without bound.
    counters->queue_full.fetch_add(1, std::memory_order_relaxed);
    std::unique_ptr<HttpConn> back(raw);
    send_busy(back->fd, limits.retry_after_s);
    {
      std::lock_guard lk(mu);
      busy.erase(back->fd);
    }
    close_conn(std::move(back));
  }

  void accept_all() {
    while (true) {
      sockaddr_storage sa{};
      socklen_t len = sizeof sa;
      const int fd = ::accept4(listen_fd, reinterpret_cast<sockaddr*>(&sa), &len, SOCK_NONBLOCK | SOCK_CLOEXEC);
      if (fd < 0) {
        if (errno == EMFILE || errno == ENFILE) out_of_descriptors();
        return;  // EAGAIN: none left
      }
      int port = 0;
      std::string key;
      const std::string ip = peer_address(sa, &port, &key);
      bool full = false;
      {
        std::lock_guard lk(mu);
        full = open >= limits.max_connections || per_peer[key] >= limits.max_per_peer;
        if (!full) {
          ++open;
          ++per_peer[key];
        } else if (per_peer[key] == 0) {
          per_peer.erase(key);
        }
      }
      if (full) {
        counters->refused_capacity.fetch_add(1, std::memory_order_relaxed);
        send_busy(fd, limits.retry_after_s);
        ::close(fd);
        continue;
      }
      const int one = 1;
      (void)::setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
      auto c = std::make_unique<HttpConn>();
      c->fd = fd;
      c->peer = ip;
      c->peer_key = key;
      c->peer_port = port;
      c->deadline = HttpClock::now() + std::chrono::milliseconds(limits.header_timeout_ms);
      c->idle = false;  // a new connection is expected to send its request
      reading.push_back(std::move(c));
    }
  }

  // Out of descriptors, the listening socket stays readable: polled as it
  // is, the loop would spin. One waiting client is told 503 through the
  // reserved descriptor, and accepting pauses for a moment.
  void out_of_descriptors() {
    counters->refused_capacity.fetch_add(1, std::memory_order_relaxed);
    if (reserve_fd >= 0) {
      ::close(reserve_fd);
      const int fd = ::accept4(listen_fd, nullptr, nullptr, SOCK_CLOEXEC);
      if (fd >= 0) {
        send_busy(fd, limits.retry_after_s);
        ::close(fd);
      }
      reserve_fd = ::open("/dev/null", O_RDONLY | O_CLOEXEC);
    }
    accept_paused_until = HttpClock::now() + std::chrono::milliseconds(100);
  }

  // An in-memory response's rest, as the socket takes it; then the
  // connection waits for its next request (or closes).
  void write_some(std::list<std::unique_ptr<HttpConn>>::iterator it) {
    HttpConn& c = **it;
    const int r = flush_out(c, limits);
    if (r == 0) {
      c.deadline = c.pace.progress + std::chrono::seconds(limits.write_timeout_s);
      return;
    }
    if (r < 0) counters->write_limits.fetch_add(1, std::memory_order_relaxed);
    if (r < 0 || c.close_after) {
      close_conn(std::move(*it));
      reading.erase(it);
      return;
    }
    rearm(c);
    // Pipelined requests behind it are looked at now.
    std::unique_ptr<HttpConn> own = std::move(*it);
    reading.erase(it);
    {
      std::lock_guard lk(mu);
      returned.push_back(std::move(own));
    }
    const char b = 1;
    (void)::write(wake[1], &b, 1);
  }

  // Reads what is there; returns false when the connection is done with
  // (an error). At the client's EOF it sets `eof` and returns true.
  bool read_some(HttpConn& c) {
    char buf[8192];
    while (true) {
      const ssize_t n = ::recv(c.fd, buf, sizeof buf, 0);
      if (n > 0) {
        if (c.idle) {  // the first byte of a request: its header's deadline starts
          c.idle = false;
          c.deadline = HttpClock::now() + std::chrono::milliseconds(limits.header_timeout_ms);
        }
        c.in.append(buf, static_cast<size_t>(n));
        if (c.in.size() > limits.max_header_bytes + 65536 + 4) return true;  // judged by the caller
        continue;
      }
      if (n == 0) {
        c.eof = true;
        return true;
      }
      return errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR;
    }
  }

  // Answers a refused request and lets the connection drain (HttpConn::draining).
  void refuse(HttpConn& c, int status) {
    send_canned(c.fd, status, reason_phrase(status), "");
    ::shutdown(c.fd, SHUT_WR);
    c.draining = true;
    c.in.clear();
    c.deadline = HttpClock::now() + std::chrono::seconds(1);
  }

  // A connection with new bytes: dispatched, refused, or left waiting.
  // Returns true iff it leaves the reading list.
  bool examine(std::unique_ptr<HttpConn>& c) {
    if (request_line_state(c->in) == -3) {
      counters->bad_requests.fetch_add(1, std::memory_order_relaxed);
      refuse(*c, 414);
      return false;
    }
    const size_t header_end = c->in.find("\r\n\r\n");
    if ((header_end == std::string::npos && c->in.size() > limits.max_header_bytes) ||
        (header_end != std::string::npos && header_end + 4 > limits.max_header_bytes)) {
      counters->header_too_large.fetch_add(1, std::memory_order_relaxed);
      refuse(*c, 431);
      return false;
    }
    HttpHead head;
    const int r = parse_request(c->in, &head);
    if (r == 1) {
      dispatch(std::move(c), std::move(head));
      return true;
    }
    if (r == 0) return false;
    counters->bad_requests.fetch_add(1, std::memory_order_relaxed);
    refuse(*c, r == -3 ? 414 : r == -2 ? 413 : 400);
    return false;
  }

  HttpReport reported;  // I/O thread

  // Connections back from the workers: what a client pipelined behind the
  // request just answered is already here and is looked at now, not when
  // (if ever) more bytes arrive.
  void take_returned() {
    std::vector<std::unique_ptr<HttpConn>> back;
    {
      std::lock_guard lk(mu);
      back.swap(returned);
    }
    for (auto& c : back) {
      if (c->writing()) {
        reading.push_back(std::move(c));
        continue;
      }
      if (!c->in.empty() && examine(c)) continue;
      if (c->eof)
        close_conn(std::move(c));  // an incomplete request, then EOF
      else
        reading.push_back(std::move(c));
    }
  }

  void run() {
    std::vector<pollfd> fds;
    std::vector<std::list<std::unique_ptr<HttpConn>>::iterator> at;
    while (!stop.load()) {
      take_returned();
      // Deadlines: a header too slow, an idle keep-alive connection.
      const auto now = HttpClock::now();
      report_refusals(*counters, reported, limits.log, now);
      auto next = now + std::chrono::seconds(1);
      for (auto it = reading.begin(); it != reading.end();) {
        if ((*it)->deadline <= now) {
          if ((*it)->writing()) {
            counters->write_limits.fetch_add(1, std::memory_order_relaxed);
            reset_on_close((*it)->fd);
          } else if (!(*it)->draining)
            ((*it)->idle ? counters->idle_closed : counters->header_timeouts).fetch_add(1, std::memory_order_relaxed);
          close_conn(std::move(*it));
          it = reading.erase(it);
          continue;
        }
        next = std::min(next, (*it)->deadline);
        ++it;
      }
      const bool paused = accept_paused_until > now;
      if (paused) next = std::min(next, accept_paused_until);
      fds.assign({{wake[0], POLLIN, 0}, {listen_fd, static_cast<short>(paused ? 0 : POLLIN), 0}});
      at.clear();
      for (auto it = reading.begin(); it != reading.end(); ++it) {
        fds.push_back({(*it)->fd, static_cast<short>((*it)->writing() ? POLLOUT : POLLIN), 0});
        at.push_back(it);
      }
      const auto wait_ms = std::chrono::duration_cast<std::chrono::milliseconds>(next - now).count() + 1;
      if (::poll(fds.data(), fds.size(), static_cast<int>(std::max<int64_t>(1, wait_ms))) <= 0) continue;
      if (fds[0].revents) {
        char b[64];
        while (::read(wake[0], b, sizeof b) > 0) {
        }
      }
      for (size_t i = 2; i < fds.size(); ++i) {
        if (!fds[i].revents) continue;
        auto it = at[i - 2];
        if ((*it)->writing()) {
          write_some(it);
          continue;
        }
        const bool alive = read_some(**it);
        if ((*it)->draining) (*it)->in.clear();
        if (alive && !(*it)->draining && examine(*it)) {
          reading.erase(it);
          continue;
        }
        if (!alive || (*it)->eof) {  // an EOF socket stays readable: never polled again
          close_conn(std::move(*it));
          reading.erase(it);
        }
      }
      if (fds[1].revents & POLLIN) accept_all();
    }
  }
};

HttpServer::HttpServer(HttpLimits limits, Handler handler, std::function<bool(const httplib::Request&)> heavy)
    : impl_(std::make_unique<Impl>()) {
  impl_->limits = limits;
  impl_->handler = std::move(handler);
  impl_->heavy = std::move(heavy);
  impl_->counters = &counters_;
}

HttpServer::~HttpServer() {
  stop();
}

Status HttpServer::start(const std::string& address, int port) {
  Impl& m = *impl_;
  if (Status st = bind_listener(address, port, &m.listen_fd, &port_); !st.is_ok()) return st;
  if (::pipe2(m.wake, O_NONBLOCK | O_CLOEXEC) != 0) return Status::unavailable("hapi: pipe2 failed");
  m.reserve_fd = ::open("/dev/null", O_RDONLY | O_CLOEXEC);
  cap_connections(m.limits);
  m.data_pool = std::make_unique<TaskPool>(std::max<size_t>(1, m.limits.data_threads), 10, m.limits.max_queued);
  m.meta_pool = std::make_unique<TaskPool>(std::max<size_t>(1, m.limits.metadata_threads), 0, m.limits.max_queued);
  m.io = std::thread([&m] { m.run(); });
  return Status::ok();
}

void HttpServer::stop() {
  Impl& m = *impl_;
  if (m.stop.exchange(true)) return;
  if (m.io.joinable()) {
    const char b = 1;
    (void)::write(m.wake[1], &b, 1);
    m.io.join();
  }
  {
    // Workers writing to slow clients see their sends fail at once.
    std::lock_guard lk(m.mu);
    for (int fd : m.busy) ::shutdown(fd, SHUT_RDWR);
  }
  if (m.data_pool) m.data_pool->shutdown();
  if (m.meta_pool) m.meta_pool->shutdown();
  for (auto& c : m.reading) ::close(c->fd);
  m.reading.clear();
  for (auto& c : m.returned) ::close(c->fd);
  m.returned.clear();
  for (int fd : {m.listen_fd, m.wake[0], m.wake[1], m.reserve_fd})
    if (fd >= 0) ::close(fd);
  m.listen_fd = m.wake[0] = m.wake[1] = m.reserve_fd = -1;
}

}  // namespace fgmcal::details
