// The HAPI 3.3 server over the archive: routing, start and stop. Section
// numbers are those of hapi-3.3.0/HAPI-data-access-spec-3.3.0.md.
#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <fstream>
#include <sstream>

#include "details/hapi_impl.h"
#include "details/tree_files.h"
#include "quicklook_page.h"

namespace fgmcal {

void HapiServer::Impl::route(const httplib::Request& req, httplib::Response& res) {
  cors(res);
  const std::string& p = req.path;
  // Section 3.1: a trailing slash is answered by a 301 to the path without
  // it, percent-encoded: no decoded byte of the request reaches the header
  // (the raw query has no control character: the parser refuses them).
  if (p.size() > 1 && p.back() == '/' && p.rfind("/hapi", 0) == 0) {
    std::string to = details::percent_encode_path(p.substr(0, p.size() - 1));
    const size_t q = req.target.find('?');
    if (q != std::string::npos) to += req.target.substr(q);
    res.status = 301;
    res.set_header("Location", to);
    return;
  }
  if (p == "/hapi") return landing(res);
  if (p == "/hapi/about") return about(req, res);
  if (p == "/hapi/capabilities") return capabilities(req, res);
  if (p == "/hapi/catalog") return catalog(req, res);
  if (p == "/hapi/info") return info(req, res);
  if (p == "/hapi/data") return data(req, res);
  if (p.rfind("/hapi/", 0) == 0) return send_status(res, kUserError, "no such endpoint");  // section 4.1
  // The daily L2 tree, read-only, for SPEDAS's downloaders (details/tree_files.h).
  if (!opts.tree_root.empty() && (p == "/themis" || p.rfind("/themis/", 0) == 0))
    return serve_tree(opts.tree_root, req, res);
  if (p == "/" || p == "/index.html") return res.set_content(kQuicklookPage, "text/html; charset=utf-8");
  if (p == "/dygraph.min.js" && !dygraph_js.empty()) return res.set_content(dygraph_js, "application/javascript");
  if (p == "/dygraph.min.css" && !dygraph_css.empty()) return res.set_content(dygraph_css, "text/css");
  res.status = 404;
  res.set_content("not found: try / or /hapi\n", "text/plain");
}

HapiServer::HapiServer(HapiOptions opts) : impl_(std::make_unique<Impl>()) {
  impl_->opts = std::move(opts);
}

HapiServer::~HapiServer() {
  stop();
}

int HapiServer::port() const {
  return impl_->port;
}

Status HapiServer::start(const std::string& address, int port) {
  Impl& m = *impl_;
  m.started = std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
  auto slurp = [](const std::string& path) {
    std::ifstream f(path, std::ios::binary);
    std::stringstream ss;
    ss << f.rdbuf();
    return ss.str();
  };
  // The chart library from Debian's installed files (no CDN: ground stations
  // are often offline); read once, so no request ever names a file.
  m.dygraph_js = slurp(m.opts.dygraphs_dir + "/dygraph.min.js");
  m.dygraph_css = slurp(m.opts.dygraphs_dir + "/dygraph.min.css");
  auto handler = [&m](const httplib::Request& req, httplib::Response& res) {
    try {
      if (req.method == "GET" || req.method == "HEAD") return m.route(req, res);
      cors(res);
      if (req.method == "OPTIONS") {
        res.status = 204;
        return;
      }
      // Section 3.1: only GET and HEAD.
      res.status = 405;
      res.set_header("Allow", "GET, HEAD");
      res.set_content("only GET and HEAD\n", "text/plain");
    } catch (...) {  // bad_alloc and the like: this request fails, the server does not
      send_status(res, kInternal);
    }
  };
  HttpLimits limits;
  limits.data_threads = static_cast<size_t>(std::max(1, m.opts.threads));
  limits.max_connections = static_cast<size_t>(std::max(1, m.opts.max_connections));
  limits.max_per_peer = static_cast<size_t>(std::max(1, m.opts.max_per_peer));
  limits.header_timeout_ms = 1000 * std::max(1, m.opts.header_timeout_s);
  limits.idle_timeout_ms = 1000 * std::max(1, m.opts.idle_timeout_s);
  limits.write_timeout_s = std::max(1, m.opts.write_timeout_s);
  limits.min_rate = static_cast<size_t>(std::max(0, m.opts.min_rate));
  limits.max_stream_s = std::max(0, m.opts.max_stream_s);
  limits.log = m.opts.log;
  // Data streams and the tree's files (downloads of up to hundreds of MB) go
  // to their own pool: metadata is never queued behind them.
  m.http = std::make_unique<HttpServer>(limits, handler, [](const httplib::Request& r) {
    return r.path == "/hapi/data" || r.path.rfind("/themis/", 0) == 0;
  });
  if (Status st = m.http->start(address, port); !st.is_ok()) return st;
  m.port = m.http->port();
  return Status::ok();
}

void HapiServer::stop() {
  if (impl_ && impl_->http) impl_->http->stop();
}

}  // namespace fgmcal
