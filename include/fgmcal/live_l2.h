// LiveL2Writer: fgm-archive's daily L2 files (`--l2-tree ROOT`, issue 36
// step 4). From what the archive holds it writes each probe's file of each UT
// day that received frames, ROOT/thP/l2/fgm/YYYY/thP_l2_fgm_YYYYMMDD_v01.cdf
// (the layout of `fgmcal l2`, CDF.md section 6), replacing it by rename so a
// reader never sees half a file. When a day's file is written:
//   - the probe's current day (its newest archived sample's UT day): at its
//     first frames, then every `interval_s` while frames keep arriving;
//   - a day that has ended (the probe has frames of a later day), and a past
//     day that receives late frames: once `grace_s` has passed since its last
//     frame arrived (or `interval_s` since its last write, whichever is first);
//   - at stop(): every day with frames not yet in its file.
// Which frames are in a file is known by the archive's row numbers; the last
// row all of whose days are written is kept in ROOT/.fgm-archive-l2, so a
// restart writes only what the previous run left unwritten (a tree without
// that file gets every archived day once).
// Thread-safety: start, stop and counts may be called from any one thread;
// the writing happens on the writer's own thread.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <map>
#include <mutex>
#include <string>
#include <thread>
#include <utility>

#include "fgmcal/status.h"

namespace fgmcal {

struct LiveL2Options {
  std::string db_path;  // the archive (fgm-archive --db)
  std::string root;     // the tree (fgm-archive --l2-tree)
  std::string generated_by;
  double interval_s = 600;  // the current day's file, rewritten at most this often
  double grace_s = 120;     // an ended day's last file: this long after its last frame
  double poll_s = 1;        // how often the archive is asked what changed
  // level 1 info (each file written), 2 warning (a file that failed, retried), 3 error.
  std::function<void(int level, const std::string&)> log;
};

struct LiveL2Counts {
  uint64_t written = 0;                      // files written
  uint64_t failed = 0;                       // writes that failed (each retried later)
  std::map<std::string, double> last_write;  // probe -> wall-clock unix s of its last file
};

class LiveL2Writer {
 public:
  explicit LiveL2Writer(LiveL2Options o);
  ~LiveL2Writer();
  LiveL2Writer(const LiveL2Writer&) = delete;
  LiveL2Writer& operator=(const LiveL2Writer&) = delete;

  // Opens the archive read-only, reads the tree's row mark, starts the thread.
  // REQUIRES: the archive exists (its writer opened it); called once.
  Status start();
  // Writes every day not yet written up to the archive's last commit, then
  // stops the thread. Idempotent.
  void stop();
  LiveL2Counts counts() const;

 private:
  struct Day {
    int64_t first_row = 0;  // the oldest row not yet in the day's file
    double last_change = 0, last_write = -1e300;
    bool dirty = false;
  };
  void run();
  Status poll();
  void write_due(bool all);
  void save_mark();

  LiveL2Options o_;
  std::thread thread_;
  std::mutex stop_mu_;  // guards stop_ for cv_
  std::condition_variable cv_;
  bool stop_ = false;
  // Owned by the writer thread (and by start() before it runs).
  std::map<std::pair<std::string, int64_t>, Day> days_;  // (probe, UT day)
  std::map<std::string, int64_t> newest_;                // probe -> its newest day
  int64_t seen_row_ = 0, saved_mark_ = -1;
  // Read by counts() from any thread.
  mutable std::mutex counts_mu_;
  LiveL2Counts counts_;
};

}  // namespace fgmcal
