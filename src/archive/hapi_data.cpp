// A HAPI data request (section 3.7): its parameters checked, its samples
// counted and found in one snapshot of the archive, the response begun in
// the format asked (hapi_binary.cpp, hapi_text.cpp write its body).
#include <cmath>
#include <memory>

#include "details/hapi_impl.h"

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
  const double advertised = advertised_stop(*ds, wall_now());
  const int64_t first_us = std::llround(ds->start * 1e6), end_us = std::llround(advertised * 1e6);
  if (*start < first_us || *stop > end_us) {
    return send_status(res, kOutsideDates,
                       "this dataset's startDate and stopDate are " + iso(ds->start) + " and " + iso(advertised));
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
  // One snapshot for the count and the stream: a frame stored in between
  // would otherwise make a binary response's length wrong, or "no data" stale.
  auto reader = ArchiveReader::open(opts.db_path);
  if (!reader.is_ok()) return send_status(res, kInternal);
  rq->reader = std::make_shared<ArchiveReader>(std::move(reader.value()));
  uint64_t samples = 0;
  if (Status st = rq->reader->begin_snapshot(); !st.is_ok()) return send_status(res, kInternal);
  if (Status st = with_spans(*rq, ArchiveReader::Columns::kTimes,
                             [&](const StoredFrame&, uint32_t begin, uint32_t end) {
                               samples += end - begin;
                               return true;
                             });
      !st.is_ok()) {
    return send_status(res, kInternal);
  }
  const bool any = samples > 0;
  res.status = 200;
  // Section 3.7.6.3: no data is HTTP 200 with HAPI 1201 in any header; CSV
  // or binary without a header then has an empty body. It says so in the
  // HTTP status message as well (section 4.2).
  if (!any) res.reason = std::string("OK - HAPI ") + std::to_string(kNoData.code) + " " + kNoData.message;
  // A HEAD request gets the same headers (its length, or chunked); the
  // server calls no provider for it.
  if (rq->format == Format::kBinary) {
    // Fixed-size records: the length is known, and a client reads a sized
    // body at half the cost of a chunked one (measured with Python's
    // http.client); a shorter stream (an error) is an abnormal end too.
    std::string header = rq->header ? header_lines(*rq, any) : std::string();
    const uint64_t length = header.size() + samples * binary_record_bytes(*rq);
    if (length == 0) return res.set_content("", mime);
    res.set_content_provider(length, mime,
                             [this, rq, header = std::move(header)](size_t, size_t, httplib::DataSink& sink) {
                               stream_binary(*rq, header, sink);
                               return true;
                             });
    return;
  }
  res.set_chunked_content_provider(mime, [this, rq, any](size_t, httplib::DataSink& sink) {
    stream_text(*rq, any, sink);
    return true;
  });
}

namespace {

// Samples [*begin, *end) of f lie in the request's range. Returns false when
// the range ends inside f: no later frame is read. Sample times grow with i
// (each step of sample_time_us is monotonic), so both ends are binary searches.
bool span_of(const StoredFrame& f, const DataRequest& rq, uint32_t* begin, uint32_t* end) {
  const auto first_at_or_after = [&](uint32_t lo, int64_t us) {
    uint32_t hi = f.samples;
    while (lo < hi) {
      const uint32_t mid = lo + (hi - lo) / 2;
      if (sample_time_us(f.start_time, f.sample_rate, mid) < us) {
        lo = mid + 1;
      } else {
        hi = mid;
      }
    }
    return lo;
  };
  *begin = first_at_or_after(0, rq.start_us);
  *end = f.samples;
  if (f.samples == 0 || sample_time_us(f.start_time, f.sample_rate, f.samples - 1) < rq.stop_us) return true;
  *end = first_at_or_after(*begin, rq.stop_us);
  return false;
}

}  // namespace

Status HapiServer::Impl::with_spans(const DataRequest& rq, ArchiveReader::Columns columns,
                                    const std::function<bool(const StoredFrame&, uint32_t, uint32_t)>& fn) const {
  const double start_s = static_cast<double>(rq.start_us) * 1e-6, stop_s = static_cast<double>(rq.stop_us) * 1e-6;
  return rq.reader->frames(
      rq.ds, start_s, stop_s,
      [&](const StoredFrame& f) {
        uint32_t begin = 0, end = 0;
        const bool more = span_of(f, rq, &begin, &end);
        if (begin < end && !fn(f, begin, end)) return false;
        return more;
      },
      columns);
}

std::string HapiServer::Impl::header_object(const DataRequest& rq, bool any) const {
  const char* fmt = rq.format == Format::kCsv ? "csv" : rq.format == Format::kBinary ? "binary" : "json";
  return std::string("{\n\"HAPI\": \"") + kHapiVersion + "\",\n\"status\": " + status_json(any ? kOk : kNoData) +
         ",\n\"format\": \"" + fmt + "\",\n" + info_fields(rq.ds, rq.want);
}

std::string HapiServer::Impl::header_lines(const DataRequest& rq, bool any) const {
  // Section 3.7.2: every header line begins with '#', and it ends with a newline.
  const std::string h = header_object(rq, any) + "\n}\n";
  std::string text;
  size_t pos = 0;
  while (pos < h.size()) {
    const size_t nl = h.find('\n', pos);
    text += '#';
    text.append(h, pos, nl - pos + 1);
    pos = nl + 1;
  }
  return text;
}

}  // namespace fgmcal
