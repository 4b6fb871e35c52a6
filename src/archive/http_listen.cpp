// HttpServer's listening socket, its connection limit against the
// descriptor limit, how a peer is counted (and whether it reset), and the report of refusals
// (details/http_conn.h).
#include <arpa/inet.h>
#include <netdb.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>

#include "details/http_conn.h"

namespace fgmcal::details {

bool peer_reset(int fd) {
  pollfd p{fd, POLLIN | POLLRDHUP, 0};
  return ::poll(&p, 1, 0) == 1 && (p.revents & (POLLERR | POLLHUP)) != 0;
}

Status bind_listener(const std::string& address, int port, int* fd, int* bound_port) {
  addrinfo hints{};
  hints.ai_family = AF_UNSPEC;
  hints.ai_socktype = SOCK_STREAM;
  hints.ai_flags = AI_PASSIVE | AI_NUMERICHOST;
  addrinfo* res = nullptr;
  if (::getaddrinfo(address.c_str(), std::to_string(port).c_str(), &hints, &res) != 0 || !res)
    return Status::invalid_argument("hapi: '" + address + "' is not a numeric address");
  *fd = ::socket(res->ai_family, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  const int one = 1;
  (void)::setsockopt(*fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
  const bool bound = *fd >= 0 && ::bind(*fd, res->ai_addr, res->ai_addrlen) == 0 && ::listen(*fd, 1024) == 0;
  ::freeaddrinfo(res);
  if (!bound) {
    const std::string why = std::strerror(errno);
    if (*fd >= 0) ::close(*fd);
    *fd = -1;
    return Status::unavailable("hapi: cannot bind " + address + ":" + std::to_string(port) + ": " + why);
  }
  sockaddr_storage sa{};
  socklen_t len = sizeof sa;
  ::getsockname(*fd, reinterpret_cast<sockaddr*>(&sa), &len);
  *bound_port = ntohs(sa.ss_family == AF_INET6 ? reinterpret_cast<sockaddr_in6*>(&sa)->sin6_port
                                               : reinterpret_cast<sockaddr_in*>(&sa)->sin_port);
  return Status::ok();
}

// Connections beyond what the descriptor limit leaves (after the database,
// files being served and ZeroMQ's own) would each meet EMFILE somewhere
// worse than accept: the connection limit is lowered to fit, and said.
void cap_connections(HttpLimits& limits) {
  rlimit rl{};
  if (::getrlimit(RLIMIT_NOFILE, &rl) != 0 || rl.rlim_cur == RLIM_INFINITY) return;
  const size_t soft = static_cast<size_t>(rl.rlim_cur);
  const size_t fit = soft - std::min<size_t>(64, soft / 2);
  if (limits.max_connections <= fit) return;
  if (limits.log)
    limits.log("http: --http-max-connections " + std::to_string(limits.max_connections) + " lowered to " +
               std::to_string(fit) + " to fit the descriptor limit (ulimit -n " + std::to_string(soft) + ")");
  limits.max_connections = fit;
}

std::string peer_address(const sockaddr_storage& sa, int* port, std::string* limit_key) {
  char ip[INET6_ADDRSTRLEN] = "?";
  *port = 0;
  limit_key->clear();
  if (sa.ss_family == AF_INET) {
    const auto* a = reinterpret_cast<const sockaddr_in*>(&sa);
    ::inet_ntop(AF_INET, &a->sin_addr, ip, sizeof ip);
    *port = ntohs(a->sin_port);
  } else if (sa.ss_family == AF_INET6) {
    const auto* a = reinterpret_cast<const sockaddr_in6*>(&sa);
    ::inet_ntop(AF_INET6, &a->sin6_addr, ip, sizeof ip);
    *port = ntohs(a->sin6_port);
    // One IPv6 host is usually given a whole /64: counted per address, it
    // could open the limit's worth from each of 2^64 of them.
    in6_addr net = a->sin6_addr;
    if (!IN6_IS_ADDR_V4MAPPED(&net)) {
      std::fill(net.s6_addr + 8, net.s6_addr + 16, 0);
      char key[INET6_ADDRSTRLEN + 3] = "?";
      ::inet_ntop(AF_INET6, &net, key, INET6_ADDRSTRLEN);
      std::strcat(key, "/64");
      limit_key->assign(key);
    }
  }
  std::string text(ip);
  if (limit_key->empty()) limit_key->assign(text);
  return text;
}

// At most every 10 s, a line saying what was refused since the last one.
void report_refusals(const HttpCounters& c, HttpReport& r, const std::function<void(const std::string&)>& log,
                     HttpClock::time_point now) {
  if (!log || now - r.last < std::chrono::seconds(10)) return;
  const uint64_t v[8] = {c.refused_capacity.load(), c.header_too_large.load(), c.header_timeouts.load(),
                         c.bad_requests.load(),     c.unsafe_headers.load(),   c.write_limits.load(),
                         c.queue_full.load(),       c.abandoned.load()};
  if (std::equal(v, v + 8, r.seen)) return;
  r.last = now;
  log("http: since the last report " + std::to_string(v[0] - r.seen[0]) + " connections refused at capacity (503), " +
      std::to_string(v[1] - r.seen[1]) + " headers too large (431), " + std::to_string(v[2] - r.seen[2]) +
      " header timeouts, " + std::to_string(v[3] - r.seen[3]) + " malformed requests (400/413/414), " +
      std::to_string(v[4] - r.seen[4]) + " responses with CR, LF or NUL in a header (500, a bug), " +
      std::to_string(v[5] - r.seen[5]) + " responses ended at a write limit, " + std::to_string(v[6] - r.seen[6]) +
      " requests refused with a full queue (503), " + std::to_string(v[7] - r.seen[7]) +
      " requests not run (their client reset the connection while they waited)");
  std::copy(v, v + 8, r.seen);
}

}  // namespace fgmcal::details
