// fgm-proxy: ZeroMQ's own forwarder (zmq_proxy) between an XSUB frontend and
// an XPUB backend, for scale-out: publishers (fgm-sim, the feed, or several
// fgmcald outputs) connect to the frontend, subscribers (sharded daemons,
// clients) connect to the backend; subscriptions travel upstream, so each
// shard only receives its probes' topics.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <zmq.hpp>

#include "fgmcal/exit_codes.h"

int main(int argc, char** argv) {
  CLI::App app{"fgm-proxy: XSUB/XPUB forwarder (zmq_proxy) for sharding fgmcald by probe topic"};
  std::string frontend, backend;
  int hwm = 10000;
  app.add_option("--frontend", frontend, "XSUB endpoint to bind (publishers connect here)")->required();
  app.add_option("--backend", backend, "XPUB endpoint to bind (subscribers connect here)")->required();
  app.add_option("--hwm", hwm, "High-water mark on both sides");
  FGMCAL_CLI_PARSE(app, argc, argv);
  try {
    zmq::context_t ctx(1);
    zmq::socket_t xsub(ctx, zmq::socket_type::xsub), xpub(ctx, zmq::socket_type::xpub);
    xsub.set(zmq::sockopt::rcvhwm, hwm);
    xpub.set(zmq::sockopt::sndhwm, hwm);
    // No NODROP here: zmq_proxy cannot wait on a full backend, so a subscriber at its HWM
    // loses frames (visible as sequence gaps). Size --hwm for the burst you expect.
    xsub.bind(frontend);
    xpub.bind(backend);
    std::fprintf(stderr, "fgm-proxy: %s (XSUB) -> %s (XPUB)\n", frontend.c_str(), backend.c_str());
    zmq::proxy(xsub, xpub);  // returns when the context terminates (signal)
  } catch (const zmq::error_t& e) {
    std::fprintf(stderr, "fgm-proxy: error: %s\n", e.what());
    return 1;
  }
  return 0;
}
