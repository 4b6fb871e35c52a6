// The HAPI 3.3 server over the archive. Section numbers below are those of
// hapi-3.3.0/HAPI-data-access-spec-3.3.0.md.
#include <httplib.h>
#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstring>
#include <ctime>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include "fgmcal/archive.h"
#include "fgmcal/hapi.h"
#include "quicklook_page.h"

namespace fgmcal {
namespace {

constexpr const char* kHapiVersion = "3.3";

// Section 4.2 (and the appendix 8.3 object): code, HTTP status, message.
struct HapiStatus {
  int code, http;
  const char* message;
};
constexpr HapiStatus kOk{1200, 200, "OK"};
constexpr HapiStatus kNoData{1201, 200, "OK - no data for time range"};
constexpr HapiStatus kUserError{1400, 400, "Bad request - user input error"};
constexpr HapiStatus kUnknownParam{1401, 400, "Bad request - unknown API parameter name"};
constexpr HapiStatus kBadStart{1402, 400, "Bad request - syntax error in start time"};
constexpr HapiStatus kBadStop{1403, 400, "Bad request - syntax error in stop time"};
constexpr HapiStatus kStartNotBeforeStop{1404, 400, "Bad request - start equal to or after stop"};
constexpr HapiStatus kOutsideDates{1405, 400, "Bad request - start < startDate and/or stop > stopDate"};
constexpr HapiStatus kUnknownDataset{1406, 404, "Bad request - unknown dataset id"};
constexpr HapiStatus kUnknownParameter{1407, 404, "Bad request - unknown dataset parameter"};
constexpr HapiStatus kTooMuch{1408, 400, "Bad request - too much time or data requested"};
constexpr HapiStatus kBadFormat{1409, 400, "Bad request - unsupported output format"};
constexpr HapiStatus kBadInclude{1410, 400, "Bad request - unsupported include value"};
constexpr HapiStatus kOrder{1411, 400, "Bad request - out-of-order or duplicate parameters"};
constexpr HapiStatus kBadResolve{1412, 400, "Bad request - unsupported resolve_references value"};
constexpr HapiStatus kBadDepth{1413, 400, "Bad request - unsupported depth value"};
constexpr HapiStatus kInternal{1500, 500, "Internal server error"};

// The dataset parameters, in the order of every info response.
enum Param { kTime = 0, kB = 1, kFlags = 2, kCalVersion = 3, kNumParams = 4 };
constexpr const char* kParamNames[kNumParams] = {"Time", "B", "flags", "cal_version"};

std::string status_json(const HapiStatus& s, const std::string& detail = {}) {
  std::string m = s.message;
  if (!detail.empty()) m += ": " + detail;
  return std::string("{\"code\": ") + std::to_string(s.code) + ", \"message\": \"" + m + "\"}";
}

// Every string we put in JSON is ours (never a request's text, section 5.2),
// but escape anyway so a cal-file name with a quote cannot break a response.
std::string json_str(std::string_view s) {
  std::string o = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') {
      o += '\\';
      o += c;
    } else if (static_cast<unsigned char>(c) < 0x20) {
      char b[8];
      std::snprintf(b, sizeof b, "\\u%04x", c);
      o += b;
    } else {
      o += c;
    }
  }
  return o + "\"";
}

std::string iso(double unix_s) {
  char b[HapiTimeFormatter::kLength];
  HapiTimeFormatter f;
  f.format(std::llround(unix_s * 1e6), b);
  return std::string(b, sizeof b);
}

// ISO 8601 duration of `s` seconds, exact for a sample period (a power of two).
std::string duration(double s) {
  char b[64];
  auto r = std::to_chars(b, b + sizeof b, s);
  return "PT" + std::string(b, r.ptr) + "S";
}

std::string http_date(double unix_s) {
  const std::time_t t = static_cast<std::time_t>(unix_s);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char b[64];
  std::strftime(b, sizeof b, "%a, %d %b %Y %H:%M:%S GMT", &tm);
  return b;
}

const char* probe_title(const std::string& probe) {
  static const std::map<std::string, const char*> kNames = {{"tha", "THEMIS-A (P5)"},
                                                            {"thb", "THEMIS-B (P1)"},
                                                            {"thc", "THEMIS-C (P2)"},
                                                            {"thd", "THEMIS-D (P3)"},
                                                            {"the", "THEMIS-E (P4)"}};
  auto it = kNames.find(probe);
  return it == kNames.end() ? "THEMIS" : it->second;
}

std::string upper(std::string s) {
  for (char& c : s) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  return s;
}

void cors(httplib::Response& res) {
  // Section 5.1.
  res.set_header("Access-Control-Allow-Origin", "*");
  res.set_header("Access-Control-Allow-Methods", "GET");
  res.set_header("Access-Control-Allow-Headers", "Content-Type");
}

void send_status(httplib::Response& res, const HapiStatus& s, const std::string& detail = {}) {
  // Section 4.2: a JSON header with only the status, even when the request
  // was for CSV or binary; the HTTP code matches the HAPI code.
  res.status = s.http;
  res.set_content(
      std::string("{\n\"HAPI\": \"") + kHapiVersion + "\",\n\"status\": " + status_json(s, detail) + "\n}\n",
      "application/json");
}

// One JSON number: shortest round-trip digits; NaN (the fill) as null, since
// JSON has no NaN and a browser's JSON.parse would refuse the literal.
void put_json_double(std::string& o, double v) {
  if (std::isnan(v) || std::isinf(v)) {
    o += "null";
    return;
  }
  char b[32];
  auto r = std::to_chars(b, b + sizeof b, v);
  o.append(b, r.ptr);
}

void put_csv_double(std::string& o, double v) {
  if (std::isnan(v)) {
    o += "NaN";  // section 3.6.9: fill "NaN" appears as NaN in CSV
    return;
  }
  char b[32];
  auto r = std::to_chars(b, b + sizeof b, v);
  o.append(b, r.ptr);
}

void put_int(std::string& o, int64_t v) {
  char b[24];
  auto r = std::to_chars(b, b + sizeof b, v);
  o.append(b, r.ptr);
}

double load_double(const unsigned char* p, uint32_t i) {
  double v;
  std::memcpy(&v, p + size_t{i} * sizeof(double), sizeof v);
  return v;
}

enum class Format { kCsv, kBinary, kJson };

struct DataRequest {
  DatasetInfo ds;
  int64_t start_us = 0, stop_us = 0;
  bool want[kNumParams] = {true, true, true, true};
  Format format = Format::kCsv;
  bool header = false;
};

// The request threads run at a lower priority (nice +10) than ingest: on a
// small machine twenty clients streaming CSV would otherwise take the CPU
// the writer needs to commit within its 0.5 s.
class NicedPool : public httplib::TaskQueue {
 public:
  explicit NicedPool(size_t n) : pool_(n) {}
  void enqueue(std::function<void()> fn) override {
    pool_.enqueue([f = std::move(fn)] {
      thread_local const bool niced = [] {
        (void)::setpriority(PRIO_PROCESS, static_cast<id_t>(::gettid()), 10);
        return true;
      }();
      (void)niced;
      f();
    });
  }
  void shutdown() override { pool_.shutdown(); }

 private:
  httplib::ThreadPool pool_;
};

}  // namespace

struct HapiServer::Impl {
  HapiOptions opts;
  httplib::Server svr;
  std::thread thread;
  int port = 0;
  std::string dygraph_js, dygraph_css;
  double started = 0;

  // The parameter list of an info response, for the wanted parameters.
  std::string parameters_json(const DatasetInfo& ds, const bool want[kNumParams]) const {
    std::vector<std::string> p;
    if (want[kTime]) {
      p.push_back("{\"name\": \"Time\", \"type\": \"isotime\", \"units\": \"UTC\", \"fill\": null, \"length\": " +
                  std::to_string(HapiTimeFormatter::kLength) + ", \"description\": \"time of the sample (UTC)\"}");
    }
    if (want[kB]) {
      p.push_back(
          "{\"name\": \"B\", \"type\": \"double\", \"units\": \"nT\", \"fill\": \"NaN\", \"size\": [3], "
          "\"coordinateSystemName\": " +
          json_str(upper(ds.coordinates)) +
          ", \"vectorComponents\": [\"x\", \"y\", \"z\"], \"label\": [\"Bx\", \"By\", \"Bz\"], "
          "\"description\": " +
          json_str("calibrated magnetic field in " + upper(ds.coordinates) +
                   (ds.coordinates == "ssl" ? " (spinning sun-sensor system)" : " (despun sun-sensor system)") +
                   "; NaN where not calibratable (non-standard mode, no cal record)") +
          "}");
    }
    if (want[kFlags]) {
      p.push_back(
          "{\"name\": \"flags\", \"type\": \"integer\", \"units\": null, \"fill\": null, \"description\": "
          "\"fgmcal frame flags (bit 0 non-standard mode, 1 Mfilter applied, 2 before first cal record, 3 record "
          "change in frame, 4 probe-E Bz drift, 5 DAC correction, 6 probe-E Bz unavailable, 7 spin tone removed "
          "exact, 8 spin tone removed live)\"}");
    }
    if (want[kCalVersion]) {
      p.push_back(
          "{\"name\": \"cal_version\", \"type\": \"integer\", \"units\": null, \"fill\": null, \"description\": "
          "\"version of the probe's cal file in use (increments at each reload)\"}");
    }
    std::string o = "[\n";
    for (size_t i = 0; i < p.size(); ++i) o += "  " + p[i] + (i + 1 < p.size() ? ",\n" : "\n");
    return o + "]";
  }

  // The body of an info response without the braces: usable in info, in a
  // data header and inside catalog?depth=all.
  std::string info_fields(const DatasetInfo& ds, const bool want[kNumParams]) const {
    const double sample_stop = ds.stop, sample_start = std::max(ds.start, ds.stop - 600.0);
    std::string o;
    o += "\"startDate\": " + json_str(iso(ds.start)) + ",\n";
    o += "\"stopDate\": " + json_str(iso(ds.stop)) + ",\n";
    o += "\"sampleStartDate\": " + json_str(iso(sample_start)) + ",\n";
    o += "\"sampleStopDate\": " + json_str(iso(sample_stop)) + ",\n";
    if (ds.rate > 0) o += "\"cadence\": " + json_str(duration(1.0 / ds.rate)) + ",\n";
    o += "\"maxRequestDuration\": " + json_str(duration(opts.max_request_s)) + ",\n";
    o += "\"description\": " +
         json_str(std::string(probe_title(ds.probe)) + " FGM " + upper(ds.datatype) + " magnetic field in " +
                  upper(ds.coordinates) + ", calibrated by fgmcald (THM-SOC-113 chain, cal files th?_fgmcal.txt)") +
         ",\n";
    o += "\"x_probe\": " + json_str(ds.probe) + ",\n\"x_datatype\": " + json_str(ds.datatype) + ",\n\"x_sampleRate\": ";
    put_json_double(o, ds.rate);
    o += ",\n\"parameters\": " + parameters_json(ds, want);
    return o;
  }

  Result<std::vector<DatasetInfo>> datasets() const {
    auto r = ArchiveReader::open(opts.db_path);
    if (!r.is_ok()) return r.status();
    return r.value().datasets();
  }

  // Checks that only `allowed` request parameters appear, each at most once
  // (section 3.1: unknown ones are an error, never ignored).
  static bool only(const httplib::Request& req, std::initializer_list<const char*> allowed, httplib::Response& res) {
    std::set<std::string> seen;
    for (const auto& [k, v] : req.params) {
      bool ok = false;
      for (const char* a : allowed) ok = ok || k == a;
      if (!ok) {
        send_status(res, kUnknownParam);
        return false;
      }
      if (!seen.insert(k).second) {
        send_status(res, kUserError, "a request parameter is given twice");
        return false;
      }
    }
    return true;
  }

  static std::optional<std::string> param(const httplib::Request& req, const char* a, const char* b = nullptr) {
    if (req.has_param(a)) return req.get_param_value(a);
    if (b && req.has_param(b)) return req.get_param_value(b);
    return std::nullopt;
  }

  // Section 3.6.1 "subsetting parameters": Time always; the rest in the
  // dataset's order, no duplicates; empty means all.
  static bool parse_parameters(const std::optional<std::string>& list, bool want[kNumParams], httplib::Response& res) {
    if (!list || list->empty()) return true;
    for (int i = 0; i < kNumParams; ++i) want[i] = i == kTime;
    int last = -1;
    size_t pos = 0;
    while (pos <= list->size()) {
      const size_t comma = std::min(list->find(',', pos), list->size());
      const std::string name = list->substr(pos, comma - pos);
      int idx = -1;
      for (int i = 0; i < kNumParams; ++i)
        if (name == kParamNames[i]) idx = i;
      if (idx < 0) {
        send_status(res, kUnknownParameter);
        return false;
      }
      if (idx <= last) {
        send_status(res, kOrder);
        return false;
      }
      want[idx] = true;
      last = idx;
      pos = comma + 1;
    }
    return true;
  }

  const DatasetInfo* find(const std::vector<DatasetInfo>& all, const std::string& id) const {
    for (const auto& d : all)
      if (d.name == id) return &d;
    return nullptr;
  }

  static double last_modified(const std::vector<DatasetInfo>& all, double fallback) {
    double m = fallback;
    for (const auto& d : all) m = std::max(m, d.modified);
    return m;
  }

  void about(const httplib::Request& req, httplib::Response& res) {
    if (!only(req, {}, res)) return;
    auto all = datasets();
    std::string o = std::string("{\n\"HAPI\": \"") + kHapiVersion + "\",\n\"status\": " + status_json(kOk) + ",\n";
    o += "\"id\": \"fgmcal/fgm-archive\",\n\"title\": \"THEMIS FGM calibrated field (fgmcal)\",\n";
    o += "\"contact\": " + json_str(opts.contact) + ",\n";
    o += "\"description\": \"THEMIS fluxgate magnetometer data calibrated in real time by fgmcald and kept by "
         "fgm-archive: nT in SSL and DSL, one dataset per probe, data type and coordinate system\"";
    if (all.is_ok() && !all.value().empty()) {
      const DatasetInfo& d = all.value().front();
      o += ",\n\"dataTest\": {\"name\": \"newest ten seconds\", \"query\": {\"dataset\": " + json_str(d.name) +
           ", \"start\": " + json_str(iso(std::max(d.start, d.stop - 10))) + ", \"stop\": " + json_str(iso(d.stop)) +
           "}}";
    }
    o += "\n}\n";
    res.set_header("Last-Modified", http_date(started));
    res.set_content(o, "application/json");
  }

  void capabilities(const httplib::Request& req, httplib::Response& res) {
    if (!only(req, {}, res)) return;
    res.set_header("Last-Modified", http_date(started));
    res.set_content(std::string("{\n\"HAPI\": \"") + kHapiVersion + "\",\n\"status\": " + status_json(kOk) +
                        ",\n\"outputFormats\": [\"csv\", \"binary\", \"json\"],\n"
                        "\"catalogDepthOptions\": [\"dataset\", \"all\"]\n}\n",
                    "application/json");
  }

  void catalog(const httplib::Request& req, httplib::Response& res) {
    if (!only(req, {"depth", "resolve_references"}, res)) return;
    const auto depth = param(req, "depth");
    if (depth && *depth != "dataset" && *depth != "all") return send_status(res, kBadDepth);
    const auto resolve = param(req, "resolve_references");
    if (resolve && *resolve != "true" && *resolve != "false") return send_status(res, kBadResolve);
    auto all = datasets();
    if (!all.is_ok()) return send_status(res, kInternal);
    const bool want[kNumParams] = {true, true, true, true};
    std::string o =
        std::string("{\n\"HAPI\": \"") + kHapiVersion + "\",\n\"status\": " + status_json(kOk) + ",\n\"catalog\": [\n";
    const auto& v = all.value();
    for (size_t i = 0; i < v.size(); ++i) {
      o += "  {\"id\": " + json_str(v[i].name) + ", \"title\": " +
           json_str(std::string(probe_title(v[i].probe)) + " FGM " + upper(v[i].datatype) + " " +
                    upper(v[i].coordinates));
      if (depth && *depth == "all") o += ",\n   \"info\": {\n" + info_fields(v[i], want) + "}";
      o += i + 1 < v.size() ? "},\n" : "}\n";
    }
    o += "]\n}\n";
    res.set_header("Last-Modified", http_date(last_modified(v, started)));
    res.set_content(o, "application/json");
  }

  void info(const httplib::Request& req, httplib::Response& res) {
    if (!only(req, {"dataset", "id", "parameters", "resolve_references"}, res)) return;
    if (req.has_param("dataset") && req.has_param("id"))
      return send_status(res, kUserError, "dataset and id both given");
    const auto id = param(req, "dataset", "id");
    if (!id) return send_status(res, kUserError, "dataset is required");
    const auto resolve = param(req, "resolve_references");
    if (resolve && *resolve != "true" && *resolve != "false") return send_status(res, kBadResolve);
    auto all = datasets();
    if (!all.is_ok()) return send_status(res, kInternal);
    const DatasetInfo* ds = find(all.value(), *id);
    if (!ds) return send_status(res, kUnknownDataset);
    bool want[kNumParams] = {true, true, true, true};
    if (!parse_parameters(param(req, "parameters"), want, res)) return;
    res.set_header("Last-Modified", http_date(ds->modified));
    res.set_content(std::string("{\n\"HAPI\": \"") + kHapiVersion + "\",\n\"status\": " + status_json(kOk) + ",\n" +
                        info_fields(*ds, want) + "\n}\n",
                    "application/json");
  }

  void data(const httplib::Request& req, httplib::Response& res) {
    if (!only(req, {"dataset", "id", "start", "time.min", "stop", "time.max", "parameters", "format", "include"},
              res)) {
      return;
    }
    if ((req.has_param("dataset") && req.has_param("id")) || (req.has_param("start") && req.has_param("time.min")) ||
        (req.has_param("stop") && req.has_param("time.max"))) {
      return send_status(res, kUserError, "a 3.x request parameter and its 2.x name both given");
    }
    const auto id = param(req, "dataset", "id");
    if (!id) return send_status(res, kUserError, "dataset is required");
    auto all = datasets();
    if (!all.is_ok()) return send_status(res, kInternal);
    const DatasetInfo* ds = find(all.value(), *id);
    if (!ds) return send_status(res, kUnknownDataset);
    auto rq = std::make_shared<DataRequest>();
    rq->ds = *ds;
    if (!parse_parameters(param(req, "parameters"), rq->want, res)) return;
    const auto start_s = param(req, "start", "time.min"), stop_s = param(req, "stop", "time.max");
    if (!start_s) return send_status(res, kUserError, "start is required");
    if (!stop_s) return send_status(res, kUserError, "stop is required");
    const auto start = parse_hapi_time(*start_s);
    if (!start) return send_status(res, kBadStart);
    const auto stop = parse_hapi_time(*stop_s);
    if (!stop) return send_status(res, kBadStop);
    if (*start >= *stop) return send_status(res, kStartNotBeforeStop);
    const int64_t first_us = std::llround(ds->start * 1e6), end_us = std::llround(ds->stop * 1e6);
    if (*start < first_us || *stop > end_us) {
      return send_status(res, kOutsideDates, "this dataset holds " + iso(ds->start) + " to " + iso(ds->stop));
    }
    if (static_cast<double>(*stop - *start) > opts.max_request_s * 1e6) {
      return send_status(res, kTooMuch, "at most " + duration(opts.max_request_s) + " per request");
    }
    if (const auto f = param(req, "format")) {
      if (*f == "csv") {
        rq->format = Format::kCsv;
      } else if (*f == "binary") {
        rq->format = Format::kBinary;
      } else if (*f == "json") {
        rq->format = Format::kJson;
      } else {
        return send_status(res, kBadFormat);
      }
    }
    if (const auto inc = param(req, "include")) {
      if (*inc != "header") return send_status(res, kBadInclude);
      rq->header = true;
    }
    rq->start_us = *start;
    rq->stop_us = *stop;
    const char* mime = rq->format == Format::kCsv      ? "text/csv"
                       : rq->format == Format::kBinary ? "application/octet-stream"
                                                       : "application/json";
    // Section 3.7.6.3: no data is HTTP 200 with HAPI 1201 in any header; CSV
    // or binary without a header then has an empty body.
    bool any = false;
    if (Status st = with_samples(*rq,
                                 [&](const StoredFrame&, uint32_t, int64_t) {
                                   any = true;
                                   return false;
                                 });
        !st.is_ok()) {
      return send_status(res, kInternal);
    }
    res.status = 200;
    if (req.method == "HEAD") {
      res.set_header("Content-Type", mime);
      return;
    }
    res.set_chunked_content_provider(mime, [this, rq, any](size_t, httplib::DataSink& sink) {
      stream(*rq, any, sink);
      return true;
    });
  }

  // Calls fn(frame, i, time_us) for each sample of the request's range, in
  // order, until it returns false.
  template <typename Fn>
  Status with_samples(const DataRequest& rq, Fn&& fn) const {
    auto r = ArchiveReader::open(opts.db_path);
    if (!r.is_ok()) return r.status();
    const double start_s = static_cast<double>(rq.start_us) * 1e-6, stop_s = static_cast<double>(rq.stop_us) * 1e-6;
    bool go = true;
    return r.value().frames(rq.ds, start_s, stop_s, [&](const StoredFrame& f) {
      // Start a little before the first sample of the range; the exact test
      // is on the rounded microseconds.
      const double skip = std::floor((start_s - f.start_time) * f.sample_rate) - 2;
      uint32_t i = skip > 0 ? static_cast<uint32_t>(std::min<double>(skip, f.samples)) : 0;
      for (; i < f.samples && go; ++i) {
        const int64_t us = sample_time_us(f.start_time, f.sample_rate, i);
        if (us < rq.start_us) continue;
        if (us >= rq.stop_us) return false;
        go = fn(f, i, us);
      }
      return go;
    });
  }

  void stream(const DataRequest& rq, bool any, httplib::DataSink& sink) const {
    std::string buf;
    buf.reserve(1 << 17);
    bool alive = true;
    auto flush = [&] {
      if (!buf.empty() && alive) alive = sink.write(buf.data(), buf.size());
      buf.clear();
    };
    const char* fmt = rq.format == Format::kCsv ? "csv" : rq.format == Format::kBinary ? "binary" : "json";
    const HapiStatus& st = any ? kOk : kNoData;
    if (rq.header || rq.format == Format::kJson) {
      std::string h = std::string("{\n\"HAPI\": \"") + kHapiVersion + "\",\n\"status\": " + status_json(st) +
                      ",\n\"format\": \"" + fmt + "\",\n" + info_fields(rq.ds, rq.want);
      if (rq.format == Format::kJson) {
        buf = h + ",\n\"data\": [\n";
      } else {
        // Section 3.7.2: every header line begins with '#', and it ends with a newline.
        h += "\n}\n";
        size_t pos = 0;
        while (pos < h.size()) {
          const size_t nl = h.find('\n', pos);
          buf += '#';
          buf.append(h, pos, nl - pos + 1);
          pos = nl + 1;
        }
      }
    }
    HapiTimeFormatter tf;
    char tbuf[HapiTimeFormatter::kLength];
    // flags and cal_version as CSV and JSON write them: ",<flags>,<cal_version>" as requested.
    const auto put_text_ints = [&](const StoredFrame& f) {
      if (rq.want[kFlags]) {
        buf += ',';
        put_int(buf, f.flags);
      }
      if (rq.want[kCalVersion]) {
        buf += ',';
        put_int(buf, static_cast<int64_t>(f.cal_version));
      }
    };
    bool first = true;
    const Status s = with_samples(rq, [&](const StoredFrame& f, uint32_t i, int64_t us) {
      tf.format(us, tbuf);
      const double b[3] = {load_double(f.bx, i), load_double(f.by, i), load_double(f.bz, i)};
      switch (rq.format) {
        case Format::kCsv:
          buf.append(tbuf, sizeof tbuf);
          if (rq.want[kB]) {
            for (double v : b) {
              buf += ',';
              put_csv_double(buf, v);
            }
          }
          put_text_ints(f);
          buf += '\n';
          break;
        case Format::kBinary: {
          buf.append(tbuf, sizeof tbuf);
          if (rq.want[kB]) buf.append(reinterpret_cast<const char*>(b), sizeof b);  // x86-64: little-endian IEEE 754
          if (rq.want[kFlags]) {
            const int32_t v = static_cast<int32_t>(f.flags);
            buf.append(reinterpret_cast<const char*>(&v), sizeof v);
          }
          if (rq.want[kCalVersion]) {
            const int32_t v = static_cast<int32_t>(f.cal_version);
            buf.append(reinterpret_cast<const char*>(&v), sizeof v);
          }
          break;
        }
        case Format::kJson:
          if (!first) buf += ",\n";
          buf += "[\"";
          buf.append(tbuf, sizeof tbuf);
          buf += '"';
          if (rq.want[kB]) {
            buf += ",[";
            for (int k = 0; k < 3; ++k) {
              if (k) buf += ',';
              put_json_double(buf, b[k]);
            }
            buf += ']';
          }
          put_text_ints(f);
          buf += ']';
          break;
      }
      first = false;
      if (buf.size() >= (1 << 16)) flush();
      return alive;
    });
    if (!s.is_ok()) {
      // Section 3.7.5: an error after the stream began ends it abnormally
      // (no final chunk), which the client must treat as a server error.
      flush();
      return;
    }
    if (rq.format == Format::kJson) buf += "\n]\n}\n";
    flush();
    if (alive) sink.done();
  }

  void route(const httplib::Request& req, httplib::Response& res) {
    cors(res);
    const std::string& p = req.path;
    // Section 3.1: a trailing slash is answered by a 301 to the path without it.
    if (p.size() > 1 && p.back() == '/' && p.rfind("/hapi", 0) == 0) {
      std::string to = p.substr(0, p.size() - 1);
      const size_t q = req.target.find('?');
      if (q != std::string::npos) to += req.target.substr(q);
      res.set_redirect(to, 301);
      return;
    }
    if (p == "/hapi") return landing(res);
    if (p == "/hapi/about") return about(req, res);
    if (p == "/hapi/capabilities") return capabilities(req, res);
    if (p == "/hapi/catalog") return catalog(req, res);
    if (p == "/hapi/info") return info(req, res);
    if (p == "/hapi/data") return data(req, res);
    if (p.rfind("/hapi/", 0) == 0) return send_status(res, kUserError, "no such endpoint");  // section 4.1
    if (p == "/" || p == "/index.html") return res.set_content(kQuicklookPage, "text/html; charset=utf-8");
    if (p == "/dygraph.min.js" && !dygraph_js.empty()) return res.set_content(dygraph_js, "application/javascript");
    if (p == "/dygraph.min.css" && !dygraph_css.empty()) return res.set_content(dygraph_css, "text/css");
    res.status = 404;
    res.set_content("not found: try / or /hapi\n", "text/plain");
  }

  void landing(httplib::Response& res) {
    auto all = datasets();
    std::string o =
        "<!doctype html><html><head><meta charset=\"utf-8\"><title>fgm-archive HAPI server</title></head><body>"
        "<h1>THEMIS FGM calibrated field: HAPI 3.3 server</h1><p>Endpoints: <a href=\"hapi/about\">about</a>, "
        "<a href=\"hapi/capabilities\">capabilities</a>, <a href=\"hapi/catalog\">catalog</a>, info, data "
        "(HAPI 3.3 specification). Live quicklook: <a href=\"/\">/</a>.</p><ul>";
    if (all.is_ok()) {
      for (const auto& d : all.value()) {
        const std::string q =
            "dataset=" + d.name + "&start=" + iso(std::max(d.start, d.stop - 60)) + "&stop=" + iso(d.stop);
        o += "<li>" + d.name + ": <a href=\"hapi/info?dataset=" + d.name + "\">info</a>, <a href=\"hapi/data?" + q +
             "\">last minute (CSV)</a></li>";
      }
    }
    o += "</ul></body></html>\n";
    res.set_content(o, "text/html; charset=utf-8");
  }
};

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
  const int threads = std::max(4, m.opts.threads);
  m.svr.new_task_queue = [threads] { return new NicedPool(static_cast<size_t>(threads)); };
  // An idle keep-alive connection holds a pool thread: keep that short.
  m.svr.set_keep_alive_timeout(2);
  m.svr.set_read_timeout(5);
  m.svr.set_write_timeout(30);
  m.svr.set_payload_max_length(64 * 1024);
  auto handler = [&m](const httplib::Request& req, httplib::Response& res) {
    try {
      m.route(req, res);
    } catch (...) {  // bad_alloc and the like: this request fails, the server does not
      send_status(res, kInternal);
    }
  };
  m.svr.Get(".*", handler);
  // Section 3.1: only GET and HEAD (cpp-httplib answers HEAD with the GET handler).
  auto refuse = [](const httplib::Request&, httplib::Response& res) {
    cors(res);
    res.status = 405;
    res.set_header("Allow", "GET, HEAD");
    res.set_content("only GET and HEAD\n", "text/plain");
  };
  m.svr.Post(".*", refuse);
  m.svr.Put(".*", refuse);
  m.svr.Patch(".*", refuse);
  m.svr.Delete(".*", refuse);
  m.svr.Options(".*", [](const httplib::Request&, httplib::Response& res) {
    cors(res);
    res.status = 204;
  });
  if (port == 0) {
    m.port = m.svr.bind_to_any_port(address);
    if (m.port <= 0) return Status::unavailable("hapi: cannot bind " + address + ":0");
  } else {
    if (!m.svr.bind_to_port(address, port)) {
      return Status::unavailable("hapi: cannot bind " + address + ":" + std::to_string(port) + ": " +
                                 std::strerror(errno));
    }
    m.port = port;
  }
  m.thread = std::thread([&m] {
    try {
      m.svr.listen_after_bind();
    } catch (...) {
    }
  });
  return Status::ok();
}

void HapiServer::stop() {
  if (!impl_) return;
  impl_->svr.stop();
  if (impl_->thread.joinable()) impl_->thread.join();
}

}  // namespace fgmcal
