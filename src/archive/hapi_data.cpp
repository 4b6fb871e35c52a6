#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstring>

#include "details/hapi_impl.h"
#include "fgmcal/shortest_double.h"

namespace fgmcal {

void HapiServer::Impl::data(const httplib::Request& req, httplib::Response& res) {
  if (!only(req, {"dataset", "id", "start", "time.min", "stop", "time.max", "parameters", "format", "include"}, res)) {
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
  // Section 3.7.6.3 / 4.2: no data says so in the HTTP status message as well.
  if (!any) res.reason = std::string("OK - HAPI ") + std::to_string(kNoData.code) + " " + kNoData.message;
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
Status HapiServer::Impl::with_samples(const DataRequest& rq, Fn&& fn) const {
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

namespace {

constexpr size_t kMaxRowBytes = HapiTimeFormatter::kLength + 3 * (kMaxDoubleChars + 1) + 2 * 24;

// A sample's CSV row (time, then the parameters asked for) at p; returns its end.
char* csv_row(char* p, const char* time, const double* b, const StoredFrame& f, const DataRequest& rq) {
  std::memcpy(p, time, HapiTimeFormatter::kLength);
  p += HapiTimeFormatter::kLength;
  if (rq.want[kB]) {
    for (int k = 0; k < 3; ++k) {
      *p++ = ',';
      p = put_csv_double(p, b[k]);
    }
  }
  if (rq.want[kFlags]) {
    *p++ = ',';
    p = std::to_chars(p, p + 24, f.flags).ptr;
  }
  if (rq.want[kCalVersion]) {
    *p++ = ',';
    p = std::to_chars(p, p + 24, static_cast<int64_t>(f.cal_version)).ptr;
  }
  *p++ = '\n';
  return p;
}

// The same in binary (section 3.7.4): the time's characters, then doubles and int32s.
char* binary_row(char* p, const char* time, const double* b, const StoredFrame& f, const DataRequest& rq) {
  std::memcpy(p, time, HapiTimeFormatter::kLength);
  p += HapiTimeFormatter::kLength;
  if (rq.want[kB]) {
    std::memcpy(p, b, 3 * sizeof(double));  // x86-64: little-endian IEEE 754
    p += 3 * sizeof(double);
  }
  if (rq.want[kFlags]) {
    const auto v = static_cast<int32_t>(f.flags);
    std::memcpy(p, &v, sizeof v);
    p += sizeof v;
  }
  if (rq.want[kCalVersion]) {
    const auto v = static_cast<int32_t>(f.cal_version);
    std::memcpy(p, &v, sizeof v);
    p += sizeof v;
  }
  return p;
}

}  // namespace

void HapiServer::Impl::stream(const DataRequest& rq, bool any, httplib::DataSink& sink) const {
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
    // CSV and binary rows are made in `row` and appended once (an append per
    // field was a tenth of a binary response's time).
    char row[kMaxRowBytes];
    switch (rq.format) {
      case Format::kCsv:
        buf.append(row, csv_row(row, tbuf, b, f, rq));
        break;
      case Format::kBinary:
        buf.append(row, binary_row(row, tbuf, b, f, rq));
        break;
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

}  // namespace fgmcal
