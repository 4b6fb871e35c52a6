// CsvSampleReader: the input read in blocks, split into lines, the lines
// parsed by CsvColumns (csv_samples.cpp) in two halves on two threads.
#include <cerrno>
#include <cstring>
#include <fstream>
#include <iostream>

#include "fgmcal/csv_samples.h"
#include "fgmcal/line_fields.h"
#include "fgmcal/thread_pool.h"

namespace fgmcal {

using details::trim_blanks;

Result<std::unique_ptr<CsvSampleReader>> CsvSampleReader::open(const std::string& path, CsvDefaults d) {
  if (path == "-") {
    struct StdinView : std::istream {
      StdinView() : std::istream(std::cin.rdbuf()) {}
    };
    return from_stream(std::make_unique<StdinView>(), "<stdin>", d);
  }
  auto f = std::make_unique<std::ifstream>(path, std::ios::binary);
  if (!*f) return Status::io_error(path + ": cannot open input: " + std::strerror(errno));
  auto r = from_stream(std::move(f), path, d);
  if (r.is_ok()) r.value()->path_ = path;
  return r;
}

Result<std::unique_ptr<CsvSampleReader>> CsvSampleReader::from_stream(std::unique_ptr<std::istream> in,
                                                                      std::string name, CsvDefaults d) {
  std::unique_ptr<CsvSampleReader> r(new CsvSampleReader());
  r->in_ = std::move(in);
  r->name_ = std::move(name);
  r->defaults_ = d;
  while (std::getline(*r->in_, r->buf_)) {
    ++r->line_no_;
    r->bytes_ += r->buf_.size() + 1;
    if (!trim_blanks(r->buf_).empty()) break;
  }
  if (trim_blanks(r->buf_).empty()) return Status::parse_error(r->name_ + ": empty input (no header row)");
  auto cols = CsvColumns::parse(r->buf_, r->name_);
  if (!cols.is_ok()) return cols.status();
  r->cols_ = cols.value();
  return r;
}

std::unique_ptr<CsvSampleReader> CsvSampleReader::replay(const std::vector<CsvSample>* rows, std::string name) {
  std::unique_ptr<CsvSampleReader> r(new CsvSampleReader());
  r->replay_ = rows;
  r->name_ = std::move(name);
  return r;
}

Result<size_t> CsvSampleReader::read(std::vector<CsvSample>& out, size_t max) {
  if (replay_) {
    const size_t n = std::min(max, replay_->size() - replay_at_);
    out.insert(out.end(), replay_->begin() + static_cast<ptrdiff_t>(replay_at_),
               replay_->begin() + static_cast<ptrdiff_t>(replay_at_ + n));
    replay_at_ += n;
    return n;
  }
  return read_text(out, max);
}

Result<bool> CsvSampleReader::find_ahead(DataType type, CsvSample* next) const {
  auto wanted = [type](const CsvSample& r) { return !r.missing && r.params.type == type; };
  if (replay_) {
    for (size_t i = replay_at_; i < replay_->size(); ++i)
      if (wanted((*replay_)[i])) {
        *next = (*replay_)[i];
        return true;
      }
    return false;
  }
  if (path_.empty()) return Status::invalid_argument(name_ + ": a stream, cannot be read ahead");
  // A second reader from the first unread byte: bytes_ counts every line handed out.
  auto f = std::make_unique<std::ifstream>(path_, std::ios::binary);
  if (!*f || !f->seekg(static_cast<std::streamoff>(bytes_)))
    return Status::io_error(path_ + ": cannot reopen to read ahead: " + std::strerror(errno));
  CsvSampleReader ahead;
  ahead.in_ = std::move(f);
  ahead.name_ = name_;
  ahead.defaults_ = defaults_;
  ahead.cols_ = cols_;
  ahead.line_no_ = line_no_;
  ahead.bytes_ = bytes_;
  std::vector<CsvSample> rows;
  rows.reserve(kSplitRows);
  while (true) {
    rows.clear();
    auto got = ahead.read_text(rows, kSplitRows);
    if (!got.is_ok()) return got.status();
    if (got.value() == 0) return false;
    for (const CsvSample& r : rows)
      if (wanted(r)) {
        *next = r;
        return true;
      }
  }
}

Status CsvSampleReader::refill() {
  // Only called with no line of the block handed out: the partial line left
  // moves to the front and the rest of the block is read after it.
  const size_t left = block_end_ - block_at_;
  if (left == block_.size()) {
    if (block_.size() >= kMaxLineBytes)
      return Status::parse_error(name_ + ":" + std::to_string(line_no_ + 1) + ": a line longer than " +
                                 std::to_string(kMaxLineBytes >> 20) + " MiB");
    block_.resize(block_.size() * 2);
  }
  std::memmove(block_.data(), block_.data() + block_at_, left);
  block_at_ = 0;
  block_end_ = left;
  in_->read(block_.data() + left, static_cast<std::streamsize>(block_.size() - left));
  block_end_ += static_cast<size_t>(in_->gcount());
  if (in_->bad()) return Status::io_error(name_ + ": read error after line " + std::to_string(line_no_));
  if (!*in_) eof_ = true;
  return Status::ok();
}

Status CsvSampleReader::next_lines(size_t max) {
  lines_.clear();
  if (block_.empty()) block_.resize(kBlockBytes);
  while (lines_.size() < max) {
    const char* from = block_.data() + block_at_;
    const size_t avail = block_end_ - block_at_;
    const char* nl = static_cast<const char*>(std::memchr(from, '\n', avail));
    size_t len = 0;
    if (nl) {
      len = static_cast<size_t>(nl - from);
      block_at_ += len + 1;
    } else if (eof_) {
      if (avail == 0) break;
      len = avail;  // the last line, without its line end
      block_at_ = block_end_;
    } else {
      if (!lines_.empty()) break;  // hand these out before the block moves
      if (Status st = refill(); !st.is_ok()) return st;
      continue;
    }
    ++line_no_;
    bytes_ += len + (nl ? 1 : 0);
    const std::string_view line(from, len);
    if (trim_blanks(line).empty()) continue;
    lines_.push_back({line, line_no_});
  }
  return Status::ok();
}

Result<size_t> CsvSampleReader::read_text(std::vector<CsvSample>& out, size_t max) {
  if (Status st = next_lines(max); !st.is_ok()) return st;
  const size_t n = lines_.size(), before = out.size();
  out.resize(before + n);
  // Each half stops at its first bad row; the earlier half's error is the first in the file.
  auto parse = [&](size_t from, size_t to, Status* err) {
    CsvColumns::StateCache cache;  // per half: its views are into this read's block
    for (size_t i = from; i < to; ++i) {
      if (Status st = cols_.parse_row(lines_[i].text, defaults_, name_, lines_[i].line_no, &out[before + i], &cache);
          !st.is_ok()) {
        *err = st;
        return;
      }
    }
  };
  Status first, second;
  if (n >= kSplitRows) {
    ThreadPool::shared().run([&] { parse(0, n / 2, &first); }, [&] { parse(n / 2, n, &second); });
  } else {
    parse(0, n, &first);
  }
  if (!first.is_ok() || !second.is_ok()) {
    out.resize(before);
    return first.is_ok() ? second : first;
  }
  return n;
}

}  // namespace fgmcal
