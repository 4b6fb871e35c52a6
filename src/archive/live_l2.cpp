#include "fgmcal/live_l2.h"

#include <chrono>
#include <cinttypes>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "details/archive_l2_day.h"
#include "details/wall_clock.h"
#include "fgmcal/archive.h"
#include "fgmcal/iso_time.h"

namespace fgmcal {
namespace {

using details::wall_now;

std::string mark_path(const std::string& root) {
  return root + "/.fgm-archive-l2";
}

// The mark file: which archive it is for, and the last row whose days are all
// written. A mark of another archive (or none, or one unreadable) is row 0.
int64_t read_mark(const LiveL2Options& o) {
  std::ifstream f(mark_path(o.root));
  std::string line, db;
  int64_t row = 0;
  bool have_row = false;
  while (std::getline(f, line)) {
    if (line.rfind("db=", 0) == 0) db = line.substr(3);
    if (line.rfind("row=", 0) == 0) have_row = std::sscanf(line.c_str() + 4, "%" SCNd64, &row) == 1;
  }
  std::error_code ec;
  const auto canon = std::filesystem::weakly_canonical(o.db_path, ec).string();
  return have_row && db == canon && row >= 0 ? row : 0;
}

}  // namespace

LiveL2Writer::LiveL2Writer(LiveL2Options o) : o_(std::move(o)) {}

LiveL2Writer::~LiveL2Writer() {
  stop();
}

Status LiveL2Writer::start() {
  std::error_code ec;
  std::filesystem::create_directories(o_.root, ec);
  if (ec) return Status::io_error(o_.root + ": cannot create the L2 tree: " + ec.message());
  seen_row_ = read_mark(o_);
  saved_mark_ = seen_row_;
  if (Status st = poll(); !st.is_ok()) return st;
  thread_ = std::thread([this] { run(); });
  return Status::ok();
}

void LiveL2Writer::stop() {
  {
    std::lock_guard<std::mutex> l(stop_mu_);
    stop_ = true;
  }
  cv_.notify_all();
  if (thread_.joinable()) thread_.join();
}

LiveL2Counts LiveL2Writer::counts() const {
  std::lock_guard<std::mutex> l(counts_mu_);
  return counts_;
}

void LiveL2Writer::run() {
  const auto period = std::chrono::duration<double>(o_.poll_s);
  for (;;) {
    {
      std::unique_lock<std::mutex> l(stop_mu_);
      if (cv_.wait_for(l, period, [this] { return stop_; })) break;
    }
    if (Status st = poll(); !st.is_ok() && o_.log) o_.log(2, "L2: " + st.message());
    write_due(false);
    save_mark();
  }
  // The archive's writer has committed its last batch before stop() (fgm-archive
  // stops this after ingest): what is left is written now.
  if (Status st = poll(); !st.is_ok() && o_.log) o_.log(2, "L2: " + st.message());
  write_due(true);
  save_mark();
}

Status LiveL2Writer::poll() {
  auto r = ArchiveReader::open(o_.db_path);
  if (!r.is_ok()) return r.status();
  auto changes = r.value().changes_since(seen_row_);
  if (!changes.is_ok()) return changes.status();
  const double now = wall_now();
  for (const ArchiveChange& c : changes.value()) {
    auto [at, fresh_day] = days_.try_emplace({c.probe, c.day});
    Day& d = at->second;
    // A day forgotten once its file was whole (write_due) that gets late
    // frames waits for the grace like any ended day, not written at once.
    const auto nw = newest_.find(c.probe);
    if (fresh_day && nw != newest_.end() && c.day < nw->second) d.last_write = now;
    if (!d.dirty) d.first_row = c.first_row;
    d.dirty = true;
    d.last_change = now;
    auto [it, fresh] = newest_.try_emplace(c.probe, c.day);
    if (!fresh && c.day > it->second) it->second = c.day;
    seen_row_ = std::max(seen_row_, c.last_row);
  }
  return Status::ok();
}

void LiveL2Writer::write_due(bool all) {
  for (auto it = days_.begin(); it != days_.end();) {
    auto& [key, d] = *it;
    const double now = wall_now();
    const bool ended = key.second < newest_[key.first];
    const bool due =
        d.dirty && (all || now - d.last_write >= o_.interval_s || (ended && now - d.last_change >= o_.grace_s));
    if (!due) {
      // An ended day whose file holds all its frames is forgotten: memory
      // stays flat in the number of days (a late frame brings it back).
      it = !d.dirty && ended ? days_.erase(it) : std::next(it);
      continue;
    }
    const auto t0 = std::chrono::steady_clock::now();
    auto w = details::write_archive_l2_day(o_.db_path, key.first, key.second, o_.root, o_.generated_by);
    const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    d.last_write = wall_now();
    std::lock_guard<std::mutex> l(counts_mu_);
    if (!w.is_ok()) {
      // Kept dirty: tried again an interval later (a full disk may have room by then).
      ++counts_.failed;
      if (o_.log) {
        char again[64];
        std::snprintf(again, sizeof again, ": not written (tried again in %g s): ", o_.interval_s);
        o_.log(2, "L2 " + key.first + " day " +
                      format_iso_time(static_cast<double>(key.second) * 86400.0).substr(0, 10) + again +
                      w.status().message());
      }
      ++it;
      continue;
    }
    d.dirty = false;
    if (w.value().path.empty()) {
      ++it;
      continue;
    }
    ++counts_.written;
    counts_.last_write[key.first] = d.last_write;
    if (o_.log) {
      char buf[160];
      std::snprintf(buf, sizeof buf,
                    " (fgl %" PRIu64 ", fgh %" PRIu64 ", fge %" PRIu64 " samples, %" PRIu64 " spin fits) in %.2f s",
                    w.value().samples[0], w.value().samples[1], w.value().samples[2], w.value().fits, secs);
      o_.log(1, "L2 " + key.first + ": wrote " + w.value().path + buf);
    }
    ++it;
  }
}

void LiveL2Writer::save_mark() {
  int64_t mark = seen_row_;
  for (const auto& [key, d] : days_)
    if (d.dirty) mark = std::min(mark, d.first_row - 1);
  if (mark == saved_mark_) return;
  std::error_code ec;
  const std::string path = mark_path(o_.root), tmp = path + ".part";
  {
    std::ofstream f(tmp, std::ios::trunc);
    f << "# fgm-archive's live L2 tree: the archive and its last row whose days are all written\n"
      << "db=" << std::filesystem::weakly_canonical(o_.db_path, ec).string() << "\nrow=" << mark << "\n";
    if (!f.flush()) {
      if (o_.log) o_.log(2, "L2: " + tmp + ": cannot write the row mark (a restart rewrites more days)");
      return;
    }
  }
  std::filesystem::rename(tmp, path, ec);
  if (!ec) saved_mark_ = mark;
}

}  // namespace fgmcal
