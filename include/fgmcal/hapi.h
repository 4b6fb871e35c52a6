// HAPI 3.3 (Heliophysics Application Programmer's Interface,
// hapi-server/data-specification, hapi-3.3.0/HAPI-data-access-spec-3.3.0.md)
// over an fgm-archive database: about, capabilities, catalog, info and data
// under /hapi, the live quicklook page at /, and (tree_root) the daily L2
// tree read-only at /themis/ for SPEDAS's downloaders.
//
// Times on the wire are integers of microseconds since 1970 (UTC, no leap
// seconds, as the mission's unix times): every outgoing time is
// yyyy-mm-ddThh:mm:ss.ssssssZ (27 characters, one length for every dataset,
// as section 3.7.6.2 requires), and a sample belongs to [start, stop) by that
// rounded time, so the output times of one response used as the start and
// stop of the next select exactly the same samples.
// Thread-safety: the parse/format functions are pure; a HapiServer is
// started and stopped from one thread; its connections are read by one I/O
// thread and answered on two pools (metadata, data) of its own.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <string_view>

#include "fgmcal/status.h"

namespace fgmcal {

// The restricted ISO 8601 of section 3.7.6.1: yyyy[-mm[-dd]] or yyyy-ddd,
// then optionally Thh[:mm[:ss[.f...]]], with or without the trailing Z
// (absent means UTC too); the day form without T. Hour 24 only as 24:00:00.
// Returns microseconds since 1970, rounded up to the next microsecond when
// more digits are given, or nullopt when `text` is not such a time.
std::optional<int64_t> parse_hapi_time(std::string_view text);

// Writes `us` as yyyy-mm-ddThh:mm:ss.ssssssZ into out[0..26] (no NUL).
// Caches the text of the last call's second and day, so a stream of times
// writes six new digits a sample; one formatter per thread.
class HapiTimeFormatter {
 public:
  static constexpr size_t kLength = 27;
  void format(int64_t us, char* out);
  // The times of samples i0 .. i0 + n - 1 of a frame (sample_time_us) into
  // out, out + stride, ...: a binary response's time column, in place.
  // REQUIRES: stride >= kLength.
  void format_samples(double start_time, double sample_rate, uint32_t i0, uint32_t n, char* out, size_t stride);

 private:
  void format_second(int64_t sec);
  int64_t day_ = INT64_MIN;
  char date_[11] = {};
  int64_t sec_ = INT64_MIN;
  char second_[20] = {};  // yyyy-mm-ddThh:mm:ss. of sec_
};

// Microseconds of sample i of a frame: start_time + i / sample_rate (the wire
// contract's definition), rounded to the nearest microsecond.
int64_t sample_time_us(double start_time, double sample_rate, uint32_t i);

struct HapiOptions {
  std::string db_path;
  std::string contact = "the operator of this fgm-archive (set --contact)";
  double max_request_s = 31 * 86400.0;                          // longer requests answer 1408
  std::string dygraphs_dir = "/usr/share/javascript/dygraphs";  // Debian's libjs-dygraphs
  std::string tree_root;                                        // served read-only at /themis/ (empty: not served)
  int threads = 32;  // data request threads; each streaming response holds one while it writes
  // The HTTP front end's limits (details/http_server.h): a connection costs
  // no thread until its whole request has arrived.
  int max_connections = 1024;  // open connections in all; beyond: 503 + Retry-After
  int max_per_peer = 256;      // open connections from one address; beyond: 503
  int header_timeout_s = 10;   // for a whole request header, from its first byte
  int idle_timeout_s = 5;      // an idle keep-alive connection is closed after this
  int write_timeout_s = 30;    // a response that makes no progress this long is ended
  int min_rate = 1024;         // bytes/s over each write_timeout_s window; slower: ended (0: none)
  int max_stream_s = 3600;     // the longest one response may take (0: none)
  // Refusals (431, 503, timeouts) are logged here, at most once per 10 s.
  std::function<void(const std::string&)> log;
};

class HapiServer {
 public:
  explicit HapiServer(HapiOptions opts);
  ~HapiServer();
  HapiServer(const HapiServer&) = delete;
  HapiServer& operator=(const HapiServer&) = delete;

  // Binds address:port (port 0 = any free port) and serves on its own threads.
  Status start(const std::string& address, int port);
  void stop();
  int port() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace fgmcal
