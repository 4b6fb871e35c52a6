// Recording: the versioned on-disk format for frame streams (raw or SSL).
//
//   file header (32 bytes): magic "FGMREC\r\n" (8), u32 version = 1, u32 kind
//     (1 = RawFrame, 2 = SslFrame), f64 created (unix s), 8 bytes: the
//     processing profile of an SslFrame recording as ASCII ("seed", "spedas"),
//     NUL-padded (all zero: not recorded, as in files written before it)
//   then records, each: u32 payload length, u32 CRC-32 (IEEE) of the topic and
//     payload, f64 receive time (unix s), u16 topic length, topic bytes,
//     payload bytes (one serialised protobuf frame)
// All integers little endian. Append-only: a record is written with a single
// write(2) and never rewritten, so after a crash (even kill -9) the file is a
// sequence of complete records possibly followed by a torn one; the reader
// returns every complete record and reports the torn tail instead of failing.
// Thread-safety: one writer or reader object per thread.
#pragma once

#include <cstdint>
#include <cstdio>
#include <string>
#include <string_view>
#include <vector>

#include "fgmcal/status.h"

namespace fgmcal {

enum class RecordingKind : uint32_t { kRaw = 1, kSsl = 2 };

inline constexpr char kRecordingMagic[8] = {'F', 'G', 'M', 'R', 'E', 'C', '\r', '\n'};
inline constexpr uint32_t kRecordingVersion = 1;
inline constexpr size_t kRecordingHeaderSize = 32;
inline constexpr uint32_t kMaxRecordPayload = 256u << 20;

uint32_t crc32_ieee(const void* data, size_t n, uint32_t crc = 0);

// Returns true iff the first bytes of `path` are the recording magic.
bool is_recording_file(const std::string& path);

class RecordingWriter {
 public:
  // Creates (truncates) `path` and writes the header, or appends to an
  // existing recording of the same kind when `append`.
  // `profile` (at most 8 characters) goes into the header of a new file.
  static Result<RecordingWriter> create(const std::string& path, RecordingKind kind, bool append = false,
                                        std::string_view profile = {});
  RecordingWriter(RecordingWriter&& o) noexcept;
  RecordingWriter& operator=(RecordingWriter&& o) noexcept;
  ~RecordingWriter();

  // Appends one record with one write(2). Returns an I/O error naming the file.
  Status append(double recv_time, std::string_view topic, const void* payload, size_t size);
  // fsync(2): everything appended so far is on stable storage.
  Status sync();
  uint64_t records() const { return records_; }

 private:
  RecordingWriter() = default;
  int fd_ = -1;
  std::string path_;
  uint64_t records_ = 0;
  std::vector<char> buf_;
};

struct RecordingFrame {
  double recv_time = 0.0;
  std::string topic;
  std::string payload;
  uint64_t offset = 0;  // byte offset of the record in the file
};

class RecordingReader {
 public:
  static Result<RecordingReader> open(const std::string& path);
  RecordingReader(RecordingReader&& o) noexcept;
  RecordingReader& operator=(RecordingReader&& o) noexcept;
  ~RecordingReader();

  RecordingKind kind() const { return kind_; }
  // The header's profile field; empty if not recorded.
  const std::string& profile() const { return profile_; }
  // Reads the next complete record into `f`. Returns false at the end of the
  // complete records; then torn_tail() tells whether bytes after them were ignored.
  bool next(RecordingFrame* f);
  bool torn_tail() const { return torn_; }
  // "<path>: torn tail at byte N (M bytes ignored: <why>)", empty if none.
  const std::string& tail_message() const { return tail_msg_; }
  uint64_t records() const { return records_; }
  // Rewinds to the first record (for --loop).
  void rewind();

 private:
  RecordingReader() = default;
  std::FILE* f_ = nullptr;
  std::string path_;
  RecordingKind kind_ = RecordingKind::kRaw;
  std::string profile_;
  uint64_t size_ = 0, pos_ = 0, records_ = 0;
  bool torn_ = false;
  std::string tail_msg_;
};

}  // namespace fgmcal
