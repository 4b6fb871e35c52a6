// The live ingest of fgm-archive: the batches of a MessageFeed (frames, and
// spin fits on fgs/<probe>) stored in one transaction each, so a frame is
// queryable well within 1 s and kill -9 loses at most the open batch.
//
// A database that refuses writes (a full disk, a read-only remount, an I/O
// error) stops nothing: the batch is rolled back and kept, with what arrives
// meanwhile, up to 100 000 messages (older ones beyond are dropped and
// counted), and tried again every second, so storing resumes by itself once
// the database takes writes again; the HAPI server keeps serving what is
// stored. A database file removed or replaced under the archive is noticed
// at the next batch and a new one is opened at the path (what the old file
// held went with it). Retention (keep_days > 0) runs between batches.
// Thread-safety: one ingest per process, on one thread.
#pragma once

#include <cstdint>
#include <functional>
#include <string>

#include "fgmcal/archive.h"
#include "fgmcal/message_feed.h"

namespace fgmcal {

// What the live feed did; logged every 10 s and at exit.
struct IngestCounts {
  uint64_t stored = 0, duplicate = 0, bad = 0, gaps = 0, commits = 0, pruned = 0, spin_fits = 0;
  uint64_t store_failures = 0, unstored = 0;  // batches the database refused; messages dropped for it
};

// level: 1 info, 2 warning, 3 error.
using IngestLog = std::function<void(int level, const std::string& message)>;

// Stores the feed's batches until it ends. `db` is the writer's path (to reopen it).
void ingest(ArchiveWriter& w, const std::string& db, transport::MessageFeed& feed, double keep_days, IngestCounts& c,
            const IngestLog& log);

}  // namespace fgmcal
