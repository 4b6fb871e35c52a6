// MetricsServer: Prometheus text at GET /metrics and a liveness check at
// GET /healthz, served by cpp-httplib on its own thread. Off by default; bind
// it to loopback unless a scraper elsewhere needs it.
// Thread-safety: start/stop from one thread; the handlers only read atomics.
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <thread>

#include "fgmcal/daemon_counters.h"
#include "fgmcal/status.h"

namespace httplib {
class Server;
}

namespace fgmcal {

class MetricsServer {
 public:
  // Returns true iff healthy; may set a one-line reason.
  using HealthFn = std::function<bool(std::string*)>;
  MetricsServer(const DaemonCounters& counters, HealthFn health);
  ~MetricsServer();

  // Binds address:port (port 0 = any free port) and starts serving.
  Status start(const std::string& address, int port);
  void stop();
  int port() const { return port_; }

 private:
  const DaemonCounters& counters_;
  HealthFn health_;
  std::unique_ptr<httplib::Server> server_;
  std::thread thread_;
  int port_ = 0;
};

}  // namespace fgmcal
