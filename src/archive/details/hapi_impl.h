// The HAPI server's state and endpoints (HapiServer's Impl), defined in one
// file per kind of knowledge: hapi_metadata.cpp (about, capabilities,
// catalog, info, the landing page), hapi_request.cpp (request parameters),
// hapi_data.cpp (a data request, counted in a snapshot), hapi_binary.cpp and
// hapi_text.cpp (the data stream in binary, CSV and JSON), hapi_server.cpp
// (routing, start, stop). Private to the archive.
#pragma once

#include <httplib.h>

#include <initializer_list>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "details/hapi_protocol.h"
#include "details/http_server.h"
#include "details/wall_clock.h"
#include "fgmcal/archive.h"
#include "fgmcal/hapi.h"

namespace fgmcal {

using namespace details;  // NOLINT: the protocol's names are this server's vocabulary

struct HapiServer::Impl {
  HapiOptions opts;
  std::unique_ptr<HttpServer> http;
  int port = 0;
  std::string dygraph_js, dygraph_css;
  double started = 0;

  // The parameter list of an info response, for the wanted parameters.
  std::string parameters_json(const DatasetInfo& ds, const bool want[kNumParams]) const;

  // The body of an info response without the braces: usable in info, in a
  // data header and inside catalog?depth=all.
  std::string info_fields(const DatasetInfo& ds, const bool want[kNumParams]) const;
  // The stopDate advertised for `ds` at wall-clock time `now` (HAPI 3.3 s.4.2,
  // after the error table: a frequently updated dataset may set stopDate in
  // the future). A dataset that received frames in the last kLiveWindow s is
  // still growing: the end of the UT day after its newest sample's, so a
  // client asking up to its "now" (telemetry latency, clock skew) gets data,
  // not 1405, and startDate..stopDate stays a request of the dataset's span
  // plus at most two days (replayed years-old telemetry is growing too). Any
  // other: just after its newest sample.
  static constexpr double kLiveWindow = 3600.0;
  static double advertised_stop(const DatasetInfo& ds, double now);

  Result<std::vector<DatasetInfo>> datasets() const;

  // Checks that only `allowed` request parameters appear, each at most once
  // (section 3.1: unknown ones are an error, never ignored).
  bool only(const httplib::Request& req, std::initializer_list<const char*> allowed, httplib::Response& res);

  std::optional<std::string> param(const httplib::Request& req, const char* a, const char* b = nullptr);

  // Section 3.6.1 "subsetting parameters": Time always; the rest in the
  // dataset's order, no duplicates; empty means all.
  bool parse_parameters(const std::optional<std::string>& list, bool want[kNumParams], httplib::Response& res);

  const DatasetInfo* find(const std::vector<DatasetInfo>& all, const std::string& id) const;

  double last_modified(const std::vector<DatasetInfo>& all, double fallback);

  void about(const httplib::Request& req, httplib::Response& res);

  void capabilities(const httplib::Request& req, httplib::Response& res);

  void catalog(const httplib::Request& req, httplib::Response& res);

  void info(const httplib::Request& req, httplib::Response& res);

  void data(const httplib::Request& req, httplib::Response& res);

  // Calls fn(frame, begin, end) for each frame holding samples of the
  // request's range, [begin, end) of its samples, in order, until fn returns
  // false. Reads rq.reader (its snapshot).
  Status with_spans(const DataRequest& rq, ArchiveReader::Columns columns,
                    const std::function<bool(const StoredFrame&, uint32_t, uint32_t)>& fn) const;

  // A data response's header (section 3.7.2) as a JSON object without its
  // closing brace, and as the '#' lines of CSV and binary.
  std::string header_object(const DataRequest& rq, bool any) const;
  std::string header_lines(const DataRequest& rq, bool any) const;

  // The body of a data response (hapi_binary.cpp, hapi_text.cpp). An error
  // after the stream began ends it without its final chunk or short of its
  // length (section 3.7.5). Binary's `header` is its header_lines (or empty),
  // made once, for the response's length too.
  void stream_binary(const DataRequest& rq, const std::string& header, httplib::DataSink& sink) const;
  void stream_text(const DataRequest& rq, bool any, httplib::DataSink& sink) const;

  void route(const httplib::Request& req, httplib::Response& res);

  void landing(httplib::Response& res);
};

}  // namespace fgmcal
