#include <algorithm>
#include <array>
#include <memory>
#include <vector>
#include <charconv>
#include <cmath>
#include <cstring>

#include "details/hapi_impl.h"
#include "fgmcal/async_writer.h"
#include "fgmcal/helper_thread.h"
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

// A chunk of the response: 256 KiB (64 KiB chunks cost four times the
// calls and wake-ups for the same bytes).
constexpr size_t kFlushBytes = size_t{1} << 18;
constexpr size_t kMaxRowBytes = HapiTimeFormatter::kLength + 3 * (kMaxDoubleChars + 1) + 2 * 24;

// A sample's CSV row (time, then the parameters asked for) at p; returns its end.
char* csv_row(char* p, const char* time, const double* b, uint32_t flags, uint64_t cal_version,
              const DataRequest& rq) {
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
    p = std::to_chars(p, p + 24, flags).ptr;
  }
  if (rq.want[kCalVersion]) {
    *p++ = ',';
    p = std::to_chars(p, p + 24, static_cast<int64_t>(cal_version)).ptr;
  }
  *p++ = '\n';
  return p;
}

// CSV rows in blocks formatted in two halves on two threads: the shortest
// round-trip doubles are most of a CSV response's cost. The samples' values
// are copied out of the frames (whose blobs live only while SQLite is on the
// row), each half is formatted into its own buffer, and both are written in order.
class CsvBlocks {
 public:
  explicit CsvBlocks(const DataRequest& rq) : rq_(rq) {
    samples_.reserve(kBlock);
    for (auto& t : text_) t.resize((kBlock / 2 + 1) * kMaxRowBytes);
  }
  // Returns false once the sink refused.
  bool add(int64_t us, const double* b, const StoredFrame& f, httplib::DataSink& sink) {
    samples_.push_back({us, {b[0], b[1], b[2]}, f.flags, f.cal_version});
    return samples_.size() < kBlock || write(sink);
  }
  bool write(httplib::DataSink& sink) {
    const size_t n = samples_.size(), mid = n / 2;
    size_t len[2] = {0, 0};
    helper_.run([&] { len[0] = format(0, mid, text_[0]); }, [&] { len[1] = format(mid, n, text_[1]); });
    samples_.clear();
    for (int k = 0; k < 2; ++k)
      if (len[k] > 0 && !sink.write(text_[k].data(), len[k])) return false;
    return true;
  }

 private:
  static constexpr size_t kBlock = 8192;
  struct Sample {
    int64_t us;
    double b[3];
    uint32_t flags;
    uint64_t cal_version;
  };
  size_t format(size_t from, size_t to, std::vector<char>& text) const {
    HapiTimeFormatter tf;  // one per thread
    char tbuf[HapiTimeFormatter::kLength];
    char* p = text.data();
    for (size_t i = from; i < to; ++i) {
      const Sample& s = samples_[i];
      tf.format(s.us, tbuf);
      p = csv_row(p, tbuf, s.b, s.flags, s.cal_version, rq_);
    }
    return static_cast<size_t>(p - text.data());
  }
  const DataRequest& rq_;
  std::vector<Sample> samples_;
  std::array<std::vector<char>, 2> text_;
  HelperThread helper_;
};

// The same in binary (section 3.7.4): the time's characters, then doubles
// and int32s, written in place (the time formatted into the record, the
// values copied from the frame's blobs: this is every byte of a binary response).
char* binary_row(char* p, HapiTimeFormatter& tf, int64_t us, const StoredFrame& f, uint32_t i,
                 const DataRequest& rq) {
  tf.format(us, p);
  p += HapiTimeFormatter::kLength;
  if (rq.want[kB]) {  // x86-64: little-endian IEEE 754, as the blobs hold them
    std::memcpy(p, f.bx + size_t{i} * sizeof(double), sizeof(double));
    std::memcpy(p + 8, f.by + size_t{i} * sizeof(double), sizeof(double));
    std::memcpy(p + 16, f.bz + size_t{i} * sizeof(double), sizeof(double));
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

// The same as a JSON array element (section 3.7.3), into `row` (replaced).
void json_row(std::string& row, const char* time, const double* b, const StoredFrame& f, const DataRequest& rq,
              bool first) {
  row.clear();
  if (!first) row += ",\n";
  row += "[\"";
  row.append(time, HapiTimeFormatter::kLength);
  row += '"';
  if (rq.want[kB]) {
    row += ",[";
    for (int k = 0; k < 3; ++k) {
      if (k) row += ',';
      put_json_double(row, b[k]);
    }
    row += ']';
  }
  if (rq.want[kFlags]) {
    row += ',';
    put_int(row, f.flags);
  }
  if (rq.want[kCalVersion]) {
    row += ',';
    put_int(row, static_cast<int64_t>(f.cal_version));
  }
  row += ']';
}

}  // namespace

void HapiServer::Impl::stream(const DataRequest& rq, bool any, httplib::DataSink& sink) const {
  // The response's next chunk: rows are written into it in place (an append
  // of a row made elsewhere was a libc call a sample). Binary chunks are sent
  // by a writer thread while the next is made (two buffers alternating): the
  // socket's copy was half of a binary response's time. CSV's blocks and JSON
  // are sent from this thread.
  std::vector<char> bufs[2] = {std::vector<char>(kFlushBytes + kMaxRowBytes),
                               std::vector<char>(rq.format == Format::kBinary ? kFlushBytes + kMaxRowBytes : 0)};
  std::vector<char>* out = &bufs[0];
  size_t used = 0;
  const auto append = [&](const std::string& t) {
    if (used + t.size() > out->size()) out->resize(used + t.size());
    std::memcpy(out->data() + used, t.data(), t.size());
    used += t.size();
  };
  bool alive = true;
  std::unique_ptr<AsyncWriter> writer;
  if (rq.format == Format::kBinary) {
    writer = std::make_unique<AsyncWriter>([&sink](const char* p, size_t n) -> std::string {
      return sink.write(p, n) ? std::string() : std::string("the client stopped reading");
    });
  }
  auto flush = [&] {
    if (used > 0 && alive) {
      if (writer) {
        alive = writer->write(out->data(), used, nullptr, 0).is_ok();
        out = out == &bufs[0] ? &bufs[1] : &bufs[0];
      } else {
        alive = sink.write(out->data(), used);
      }
    }
    used = 0;
  };
  // Before the stream ends: what the writer holds is sent (or failed).
  auto drain = [&] {
    if (writer) alive = writer->finish().is_ok() && alive;
  };
  const char* fmt = rq.format == Format::kCsv ? "csv" : rq.format == Format::kBinary ? "binary" : "json";
  const HapiStatus& st = any ? kOk : kNoData;
  std::string text;  // the header, and each JSON row
  if (rq.header || rq.format == Format::kJson) {
    std::string h = std::string("{\n\"HAPI\": \"") + kHapiVersion + "\",\n\"status\": " + status_json(st) +
                    ",\n\"format\": \"" + fmt + "\",\n" + info_fields(rq.ds, rq.want);
    if (rq.format == Format::kJson) {
      text = h + ",\n\"data\": [\n";
    } else {
      // Section 3.7.2: every header line begins with '#', and it ends with a newline.
      h += "\n}\n";
      size_t pos = 0;
      while (pos < h.size()) {
        const size_t nl = h.find('\n', pos);
        text += '#';
        text.append(h, pos, nl - pos + 1);
        pos = nl + 1;
      }
    }
    append(text);
  }
  HapiTimeFormatter tf;
  char tbuf[HapiTimeFormatter::kLength];
  bool first = true;
  std::unique_ptr<CsvBlocks> csv;
  if (rq.format == Format::kCsv) csv = std::make_unique<CsvBlocks>(rq);
  const Status s = with_samples(rq, [&](const StoredFrame& f, uint32_t i, int64_t us) {
    if (rq.format == Format::kBinary) {
      used = static_cast<size_t>(binary_row(out->data() + used, tf, us, f, i, rq) - out->data());
      if (used >= kFlushBytes) flush();
      return alive;
    }
    const double b[3] = {load_double(f.bx, i), load_double(f.by, i), load_double(f.bz, i)};
    if (rq.format == Format::kCsv) {  // formatted by the block (its own time formatters)
      if (used > 0) flush();          // the header first
      alive = alive && csv->add(us, b, f, sink);
      return alive;
    }
    tf.format(us, tbuf);
    json_row(text, tbuf, b, f, rq, first);
    append(text);
    first = false;
    if (used >= kFlushBytes) flush();
    return alive;
  });
  if (csv && alive) {
    flush();
    alive = csv->write(sink);
  }
  if (!s.is_ok()) {
    // Section 3.7.5: an error after the stream began ends it abnormally
    // (no final chunk), which the client must treat as a server error.
    flush();
    drain();
    return;
  }
  if (rq.format == Format::kJson) append("\n]\n}\n");
  flush();
  drain();
  if (alive) sink.done();
}

}  // namespace fgmcal
