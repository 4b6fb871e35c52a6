// A TCP connection to 127.0.0.1:port for the HTTP front end's tests, with a
// receive timeout so a server that never answers fails the test, not hangs it,
// and a GET read to the server's close over it.
#pragma once

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <sys/time.h>
#include <unistd.h>

#include <cstdint>
#include <string>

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

// Sends `GET path` with Connection: close on `fd` and returns what comes back
// until the server closes (or the receive timeout); closes `fd`.
inline std::string get_until_close(int fd, const std::string& path) {
  const std::string req = "GET " + path + " HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n";
  (void)::send(fd, req.data(), req.size(), MSG_NOSIGNAL);
  std::string got;
  char buf[65536];
  ssize_t n;
  while ((n = ::recv(fd, buf, sizeof buf, 0)) > 0) got.append(buf, static_cast<size_t>(n));
  ::close(fd);
  return got;
}

}  // namespace fgmcal::test_support
