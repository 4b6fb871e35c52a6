// HttpServer's I/O thread (http_server.h): accept, read, deadlines, limits,
// and the hand-off of whole requests to the pools.
#include "details/http_server.h"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netdb.h>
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
  int wake[2] = {-1, -1};  // workers hand connections back through here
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
    if (--per_peer[c->peer] == 0) per_peer.erase(c->peer);
  }

  void give_back(std::unique_ptr<HttpConn> c, bool keep) {
    {
      std::lock_guard lk(mu);
      busy.erase(c->fd);
    }
    if (!keep) return close_conn(std::move(c));
    c->idle = c->in.empty();
    c->deadline =
        HttpClock::now() + std::chrono::milliseconds(c->idle ? limits.idle_timeout_ms : limits.header_timeout_ms);
    {
      std::lock_guard lk(mu);
      returned.push_back(std::move(c));
    }
    const char b = 1;
    (void)::write(wake[1], &b, 1);
  }

  void dispatch(std::unique_ptr<HttpConn> c, HttpHead head) {
    c->in.erase(0, head.consumed);
    {
      std::lock_guard lk(mu);
      busy.insert(c->fd);
    }
    // The worker blocks on writes (with the write timeout), not the I/O thread.
    const int fl = ::fcntl(c->fd, F_GETFL);
    (void)::fcntl(c->fd, F_SETFL, fl & ~O_NONBLOCK);
    TaskPool& pool = heavy(head.req) ? *data_pool : *meta_pool;
    auto* raw = c.release();
    auto h = std::make_shared<HttpHead>(std::move(head));
    pool.post([this, raw, h] {
      std::unique_ptr<HttpConn> conn(raw);
      bool keep = false;
      try {
        keep = answer(*conn, *h, handler, limits, *counters);
      } catch (...) {  // bad_alloc: this connection fails, the server does not
        keep = false;
      }
      if (keep) (void)::fcntl(conn->fd, F_SETFL, ::fcntl(conn->fd, F_GETFL) | O_NONBLOCK);
      give_back(std::move(conn), keep && !stop.load());
    });
  }

  void accept_all() {
    while (true) {
      sockaddr_storage sa{};
      socklen_t len = sizeof sa;
      const int fd = ::accept4(listen_fd, reinterpret_cast<sockaddr*>(&sa), &len, SOCK_NONBLOCK | SOCK_CLOEXEC);
      if (fd < 0) return;  // EAGAIN: none left (or EMFILE: tried again at the next wake-up)
      char ip[INET6_ADDRSTRLEN] = "?";
      int port = 0;
      if (sa.ss_family == AF_INET) {
        const auto* a = reinterpret_cast<const sockaddr_in*>(&sa);
        ::inet_ntop(AF_INET, &a->sin_addr, ip, sizeof ip);
        port = ntohs(a->sin_port);
      } else if (sa.ss_family == AF_INET6) {
        const auto* a = reinterpret_cast<const sockaddr_in6*>(&sa);
        ::inet_ntop(AF_INET6, &a->sin6_addr, ip, sizeof ip);
        port = ntohs(a->sin6_port);
      }
      bool full = false;
      {
        std::lock_guard lk(mu);
        full = open >= limits.max_connections || per_peer[ip] >= limits.max_per_peer;
        if (!full) {
          ++open;
          ++per_peer[ip];
        } else if (per_peer[ip] == 0) {
          per_peer.erase(ip);
        }
      }
      if (full) {
        counters->refused_capacity.fetch_add(1, std::memory_order_relaxed);
        send_canned(fd, 503, "Service Unavailable", "Retry-After: " + std::to_string(limits.retry_after_s) + "\r\n");
        ::close(fd);
        continue;
      }
      const int one = 1;
      (void)::setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
      auto c = std::make_unique<HttpConn>();
      c->fd = fd;
      c->peer = ip;
      c->peer_port = port;
      c->deadline = HttpClock::now() + std::chrono::milliseconds(limits.header_timeout_ms);
      c->idle = false;  // a new connection is expected to send its request
      reading.push_back(std::move(c));
    }
  }

  // Reads what is there; returns false when the connection is done with.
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
      if (n == 0) return false;
      return errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR;
    }
  }

  // Answers a refused request and lets the connection drain (HttpConn::draining).
  void refuse(HttpConn& c, int status, const char* reason) {
    send_canned(c.fd, status, reason, "");
    ::shutdown(c.fd, SHUT_WR);
    c.draining = true;
    c.in.clear();
    c.deadline = HttpClock::now() + std::chrono::seconds(1);
  }

  // A connection with new bytes: dispatched, refused, or left waiting.
  // Returns true iff it leaves the reading list.
  bool examine(std::unique_ptr<HttpConn>& c) {
    const size_t header_end = c->in.find("\r\n\r\n");
    if ((header_end == std::string::npos && c->in.size() > limits.max_header_bytes) ||
        (header_end != std::string::npos && header_end + 4 > limits.max_header_bytes)) {
      counters->header_too_large.fetch_add(1, std::memory_order_relaxed);
      refuse(*c, 431, "Request Header Fields Too Large");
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
    if (r == -2)
      refuse(*c, 413, "Content Too Large");
    else
      refuse(*c, 400, "Bad Request");
    return false;
  }

  // At most every 10 s, a line saying what was refused since the last one.
  void report(HttpClock::time_point now) {
    if (!limits.log || now - last_report < std::chrono::seconds(10)) return;
    const uint64_t v[4] = {counters->refused_capacity.load(), counters->header_too_large.load(),
                           counters->header_timeouts.load(), counters->bad_requests.load()};
    if (std::equal(v, v + 4, reported)) return;
    last_report = now;
    limits.log("http: since the last report " + std::to_string(v[0] - reported[0]) +
               " connections refused at capacity (503), " + std::to_string(v[1] - reported[1]) +
               " headers too large (431), " + std::to_string(v[2] - reported[2]) + " header timeouts, " +
               std::to_string(v[3] - reported[3]) + " malformed requests (400/413)");
    std::copy(v, v + 4, reported);
  }
  HttpClock::time_point last_report = HttpClock::now() - std::chrono::hours(1);
  uint64_t reported[4] = {0, 0, 0, 0};

  void run() {
    std::vector<pollfd> fds;
    std::vector<std::list<std::unique_ptr<HttpConn>>::iterator> at;
    while (!stop.load()) {
      {
        std::lock_guard lk(mu);
        for (auto& c : returned) reading.push_back(std::move(c));
        returned.clear();
      }
      // Deadlines: a header too slow, an idle keep-alive connection.
      const auto now = HttpClock::now();
      report(now);
      auto next = now + std::chrono::seconds(1);
      for (auto it = reading.begin(); it != reading.end();) {
        if ((*it)->deadline <= now) {
          if (!(*it)->draining)
            ((*it)->idle ? counters->idle_closed : counters->header_timeouts).fetch_add(1, std::memory_order_relaxed);
          close_conn(std::move(*it));
          it = reading.erase(it);
          continue;
        }
        next = std::min(next, (*it)->deadline);
        ++it;
      }
      fds.assign({{wake[0], POLLIN, 0}, {listen_fd, POLLIN, 0}});
      at.clear();
      for (auto it = reading.begin(); it != reading.end(); ++it) {
        fds.push_back({(*it)->fd, POLLIN, 0});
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
        const bool alive = read_some(**it);
        if ((*it)->draining) (*it)->in.clear();
        if (!alive) {
          close_conn(std::move(*it));
          reading.erase(it);
          continue;
        }
        if (!(*it)->draining && examine(*it)) reading.erase(it);
      }
      if (fds[1].revents) accept_all();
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
  addrinfo hints{};
  hints.ai_family = AF_UNSPEC;
  hints.ai_socktype = SOCK_STREAM;
  hints.ai_flags = AI_PASSIVE | AI_NUMERICHOST;
  addrinfo* res = nullptr;
  if (::getaddrinfo(address.c_str(), std::to_string(port).c_str(), &hints, &res) != 0 || !res)
    return Status::invalid_argument("hapi: '" + address + "' is not a numeric address");
  m.listen_fd = ::socket(res->ai_family, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  const int one = 1;
  (void)::setsockopt(m.listen_fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
  const bool bound =
      m.listen_fd >= 0 && ::bind(m.listen_fd, res->ai_addr, res->ai_addrlen) == 0 && ::listen(m.listen_fd, 1024) == 0;
  ::freeaddrinfo(res);
  if (!bound) {
    const std::string why = std::strerror(errno);
    if (m.listen_fd >= 0) ::close(m.listen_fd);
    m.listen_fd = -1;
    return Status::unavailable("hapi: cannot bind " + address + ":" + std::to_string(port) + ": " + why);
  }
  sockaddr_storage sa{};
  socklen_t len = sizeof sa;
  ::getsockname(m.listen_fd, reinterpret_cast<sockaddr*>(&sa), &len);
  port_ = ntohs(sa.ss_family == AF_INET6 ? reinterpret_cast<sockaddr_in6*>(&sa)->sin6_port
                                         : reinterpret_cast<sockaddr_in*>(&sa)->sin_port);
  if (::pipe2(m.wake, O_NONBLOCK | O_CLOEXEC) != 0) return Status::unavailable("hapi: pipe2 failed");
  m.data_pool = std::make_unique<TaskPool>(std::max<size_t>(1, m.limits.data_threads), 10);
  m.meta_pool = std::make_unique<TaskPool>(std::max<size_t>(1, m.limits.metadata_threads), 0);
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
  for (int fd : {m.listen_fd, m.wake[0], m.wake[1]})
    if (fd >= 0) ::close(fd);
  m.listen_fd = m.wake[0] = m.wake[1] = -1;
}

}  // namespace fgmcal::details
