// A TCP connection to 127.0.0.1:port for the HTTP front end's tests, with a
// receive timeout so a server that never answers fails the test, not hangs it.
#pragma once

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <sys/time.h>
#include <unistd.h>

#include <cstdint>

namespace fgmcal::test_support {

// Connects `fd` (a new socket when -1) to 127.0.0.1:port; returns it, or -1
// (the socket closed) when the connection is refused.
inline int connect_loopback(int port, int timeout_s, int fd = -1) {
  if (fd < 0) fd = ::socket(AF_INET, SOCK_STREAM, 0);
  timeval tv{timeout_s, 0};
  ::setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(static_cast<uint16_t>(port));
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
    ::close(fd);
    return -1;
  }
  return fd;
}

}  // namespace fgmcal::test_support
