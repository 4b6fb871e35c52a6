#include "fgmcal/metrics_server.h"

#include <httplib.h>

namespace fgmcal {

MetricsServer::MetricsServer(const DaemonCounters& counters, HealthFn health)
    : counters_(counters), health_(std::move(health)) {}

MetricsServer::~MetricsServer() {
  stop();
}

Status MetricsServer::start(const std::string& address, int port) {
  server_ = std::make_unique<httplib::Server>();
  server_->Get("/metrics", [this](const httplib::Request&, httplib::Response& res) {
    res.set_content(counters_.to_prometheus(), "text/plain; version=0.0.4; charset=utf-8");
  });
  server_->Get("/healthz", [this](const httplib::Request&, httplib::Response& res) {
    std::string why;
    const bool ok = health_ ? health_(&why) : true;
    res.status = ok ? 200 : 503;
    res.set_content(ok ? "ok\n" : "unhealthy: " + why + "\n", "text/plain");
  });
  if (port == 0) {
    port_ = server_->bind_to_any_port(address.c_str());
    if (port_ <= 0) return Status::unavailable("metrics: cannot bind " + address + ":0");
  } else {
    if (!server_->bind_to_port(address.c_str(), port)) {
      return Status::unavailable("metrics: cannot bind " + address + ":" + std::to_string(port));
    }
    port_ = port;
  }
  thread_ = std::thread([this] { server_->listen_after_bind(); });
  return Status::ok();
}

void MetricsServer::stop() {
  if (server_) server_->stop();
  if (thread_.joinable()) thread_.join();
  server_.reset();
}

}  // namespace fgmcal
