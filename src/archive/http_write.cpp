// HttpServer's writes (details/http_conn.h) under the write limits: a
// stream's in its worker, an in-memory response's rest in the I/O thread
// (non-blocking). SO_SNDTIMEO alone was restarted by every byte copied, so a
// reader taking a byte at a time held a worker for ever: here it only wakes
// the worker to look at the limits, which count from the response's start.
#include <fcntl.h>
#include <sys/socket.h>

#include <algorithm>
#include <cerrno>

#include "details/http_conn.h"

namespace fgmcal::details {
namespace {

bool cut(int fd) {
  reset_on_close(fd);
  return false;
}

}  // namespace

void reset_on_close(int fd) {
  const linger now{1, 0};
  (void)::setsockopt(fd, SOL_SOCKET, SO_LINGER, &now, sizeof now);
}

bool pace_ok(HttpPace& p, const HttpLimits& limits, HttpClock::time_point now) {
  if (limits.max_stream_s > 0 && now - p.start >= std::chrono::seconds(limits.max_stream_s)) return false;
  const auto window = std::chrono::seconds(std::max(1, limits.write_timeout_s));
  if (now - p.window_start >= window) {
    const double secs = std::chrono::duration<double>(now - p.window_start).count();
    if (limits.min_rate > 0 && static_cast<double>(p.window_bytes) < static_cast<double>(limits.min_rate) * secs)
      return false;
    p.window_start = now;
    p.window_bytes = 0;
  }
  return now - p.progress < std::chrono::seconds(limits.write_timeout_s);
}

bool out_pieces(HttpOut& o, iovec* v, int n) {
  if (o.buffer) {
    for (int i = 0; i < n; ++i) o.buffer->append(static_cast<const char*>(v[i].iov_base), v[i].iov_len);
    return true;
  }
  while (n > 0) {
    msghdr m{};
    m.msg_iov = v;
    m.msg_iovlen = static_cast<size_t>(n);
    // A blocking send, woken by SO_SNDTIMEO at least once a second to look
    // at the limits (stream_mode): the kernel's own wait, as fast as a raw copy.
    ssize_t w = ::sendmsg(o.fd, &m, MSG_NOSIGNAL);
    if (w < 0 && errno == EINTR) continue;
    if (w < 0 && errno != EAGAIN && errno != EWOULDBLOCK) return false;
    if (w > 0) {
      o.pace->progress = HttpClock::now();
      o.pace->window_bytes += static_cast<uint64_t>(w);
    }
    // A fast reader is held to the longest stream too: the stream's snapshot
    // keeps the database's WAL from being checkpointed while it runs.
    if (!pace_ok(*o.pace, *o.limits, HttpClock::now())) return cut(o.fd);
    if (w < 0) continue;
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

void stream_mode(int fd, bool on) {
  const int fl = ::fcntl(fd, F_GETFL);
  (void)::fcntl(fd, F_SETFL, on ? fl & ~O_NONBLOCK : fl | O_NONBLOCK);
  timeval tv{on ? 1 : 0, 0};
  (void)::setsockopt(fd, SOL_SOCKET, SO_SNDTIMEO, &tv, sizeof tv);
}

bool out_all(HttpOut& o, const char* p, size_t n) {
  iovec v{const_cast<char*>(p), n};
  return out_pieces(o, &v, 1);
}

int flush_out(HttpConn& c, const HttpLimits& limits) {
  while (c.writing()) {
    const ssize_t w = ::send(c.fd, c.out.data() + c.out_at, c.out.size() - c.out_at, MSG_NOSIGNAL | MSG_DONTWAIT);
    if (w < 0) {
      if (errno == EINTR) continue;
      if (errno != EAGAIN && errno != EWOULDBLOCK) return -1;
      return pace_ok(c.pace, limits, HttpClock::now()) ? 0 : (cut(c.fd), -1);
    }
    c.out_at += static_cast<size_t>(w);
    c.pace.progress = HttpClock::now();
    c.pace.window_bytes += static_cast<uint64_t>(w);
  }
  c.out.clear();
  c.out_at = 0;
  return 1;
}

}  // namespace fgmcal::details
