// A HAPI data response in CSV (section 3.7.1) and JSON (section 3.7.3):
// rows of the time, then each parameter asked for, in text.
#include <array>
#include <charconv>
#include <cstring>
#include <memory>
#include <vector>

#include "details/hapi_impl.h"
#include "fgmcal/shortest_double.h"
#include "fgmcal/thread_pool.h"

namespace fgmcal {
namespace {

// A chunk of the response: 256 KiB (64 KiB chunks cost four times the
// calls and wake-ups for the same bytes).
constexpr size_t kFlushBytes = size_t{1} << 18;
constexpr size_t kMaxRowBytes = HapiTimeFormatter::kLength + 3 * (kMaxDoubleChars + 1) + 2 * 24;

// A sample's CSV row (time, then the parameters asked for) at p; returns its end.
char* csv_row(char* p, const char* time, const double* b, uint32_t flags, uint64_t cal_version, const DataRequest& rq) {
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
    ThreadPool::shared().run([&] { len[0] = format(0, mid, text_[0]); }, [&] { len[1] = format(mid, n, text_[1]); });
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
};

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

void HapiServer::Impl::stream_text(const DataRequest& rq, bool any, httplib::DataSink& sink) const {
  // The response's next chunk: rows are written into it in place (an append
  // of a row made elsewhere was a libc call a sample). CSV is formatted by
  // its blocks, which send their own text.
  std::vector<char> buf(kFlushBytes + kMaxRowBytes);
  size_t used = 0;
  const auto append = [&](const std::string& t) {
    if (used + t.size() > buf.size()) buf.resize(used + t.size());
    std::memcpy(buf.data() + used, t.data(), t.size());
    used += t.size();
  };
  bool alive = true;
  const auto flush = [&] {
    if (used > 0 && alive) alive = sink.write(buf.data(), used);
    used = 0;
  };
  std::string text;  // each JSON row
  if (rq.format == Format::kJson) {
    append(header_object(rq, any) + ",\n\"data\": [\n");
  } else if (rq.header) {
    append(header_lines(rq, any));
  }
  HapiTimeFormatter tf;
  char tbuf[HapiTimeFormatter::kLength];
  bool first = true;
  std::unique_ptr<CsvBlocks> csv;
  if (rq.format == Format::kCsv) csv = std::make_unique<CsvBlocks>(rq);
  const Status s = with_spans(rq, ArchiveReader::Columns::kValues, [&](const StoredFrame& f, uint32_t i, uint32_t end) {
    for (; i < end && alive; ++i) {
      const int64_t us = sample_time_us(f.start_time, f.sample_rate, i);
      const double b[3] = {load_double(f.bx, i), load_double(f.by, i), load_double(f.bz, i)};
      if (csv) {                // formatted by the block (its own time formatters)
        if (used > 0) flush();  // the header first
        alive = alive && csv->add(us, b, f, sink);
        continue;
      }
      tf.format(us, tbuf);
      json_row(text, tbuf, b, f, rq, first);
      append(text);
      first = false;
      if (used >= kFlushBytes) flush();
    }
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
    return;
  }
  if (rq.format == Format::kJson) append("\n]\n}\n");
  flush();
  if (alive) sink.done();
}

}  // namespace fgmcal
