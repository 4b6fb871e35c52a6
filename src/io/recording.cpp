#include "fgmcal/recording.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <chrono>
#include <cstring>

namespace fgmcal {
namespace {

void put_u32(char* p, uint32_t v) {
  for (int i = 0; i < 4; ++i) p[i] = static_cast<char>((v >> (8 * i)) & 0xFF);
}
void put_u16(char* p, uint16_t v) {
  p[0] = static_cast<char>(v & 0xFF);
  p[1] = static_cast<char>(v >> 8);
}
void put_f64(char* p, double v) {
  uint64_t u;
  std::memcpy(&u, &v, 8);
  for (int i = 0; i < 8; ++i) p[i] = static_cast<char>((u >> (8 * i)) & 0xFF);
}
uint32_t get_u32(const unsigned char* p) {
  return uint32_t{p[0]} | (uint32_t{p[1]} << 8) | (uint32_t{p[2]} << 16) | (uint32_t{p[3]} << 24);
}
uint16_t get_u16(const unsigned char* p) {
  return static_cast<uint16_t>(p[0] | (p[1] << 8));
}
double get_f64(const unsigned char* p) {
  uint64_t u = 0;
  for (int i = 0; i < 8; ++i) u |= uint64_t{p[i]} << (8 * i);
  double v;
  std::memcpy(&v, &u, 8);
  return v;
}

}  // namespace

uint32_t crc32_ieee(const void* data, size_t n, uint32_t crc) {
  static const auto table = [] {
    std::array<uint32_t, 256> t{};
    for (uint32_t i = 0; i < 256; ++i) {
      uint32_t c = i;
      for (int k = 0; k < 8; ++k) c = c & 1 ? 0xEDB88320u ^ (c >> 1) : c >> 1;
      t[i] = c;
    }
    return t;
  }();
  const auto* p = static_cast<const unsigned char*>(data);
  crc = ~crc;
  for (size_t i = 0; i < n; ++i) crc = table[(crc ^ p[i]) & 0xFF] ^ (crc >> 8);
  return ~crc;
}

bool is_recording_file(const std::string& path) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) return false;
  char m[8] = {};
  const bool ok = std::fread(m, 1, 8, f) == 8 && std::memcmp(m, kRecordingMagic, 8) == 0;
  std::fclose(f);
  return ok;
}

Result<RecordingWriter> RecordingWriter::create(const std::string& path, RecordingKind kind, bool append,
                                                std::string_view profile) {
  RecordingWriter w;
  w.path_ = path;
  if (append && is_recording_file(path)) {
    auto r = RecordingReader::open(path);
    if (!r.is_ok()) return r.status();
    if (r.value().kind() != kind) return Status::invalid_argument(path + ": existing recording has another kind");
    w.fd_ = ::open(path.c_str(), O_WRONLY | O_APPEND | O_CLOEXEC);
  } else {
    w.fd_ = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    if (w.fd_ >= 0) {
      char h[kRecordingHeaderSize] = {};
      std::memcpy(h, kRecordingMagic, 8);
      put_u32(h + 8, kRecordingVersion);
      put_u32(h + 12, static_cast<uint32_t>(kind));
      put_f64(h + 16, std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count());
      if (!profile.empty()) std::memcpy(h + 24, profile.data(), std::min<size_t>(profile.size(), 8));
      if (::write(w.fd_, h, sizeof h) != static_cast<ssize_t>(sizeof h)) {
        return Status::io_error(path + ": cannot write header: " + std::strerror(errno));
      }
    }
  }
  if (w.fd_ < 0) return Status::io_error(path + ": cannot open for writing: " + std::strerror(errno));
  w.buf_.reserve(1 << 16);
  return w;
}

RecordingWriter::RecordingWriter(RecordingWriter&& o) noexcept
    : fd_(o.fd_), path_(std::move(o.path_)), records_(o.records_), buf_(std::move(o.buf_)) {
  o.fd_ = -1;
}
RecordingWriter& RecordingWriter::operator=(RecordingWriter&& o) noexcept {
  if (this != &o) {
    if (fd_ >= 0) ::close(fd_);
    fd_ = o.fd_;
    path_ = std::move(o.path_);
    records_ = o.records_;
    buf_ = std::move(o.buf_);
    o.fd_ = -1;
  }
  return *this;
}
RecordingWriter::~RecordingWriter() {
  if (fd_ >= 0) ::close(fd_);
}

Status RecordingWriter::append(double recv_time, std::string_view topic, const void* payload, size_t size) {
  if (size > kMaxRecordPayload || topic.size() > 0xFFFF) return Status::invalid_argument(path_ + ": record too large");
  const size_t total = 18 + topic.size() + size;
  buf_.resize(total);
  char* p = buf_.data();
  put_u32(p, static_cast<uint32_t>(size));
  uint32_t crc = crc32_ieee(topic.data(), topic.size());
  crc = crc32_ieee(payload, size, crc);
  put_u32(p + 4, crc);
  put_f64(p + 8, recv_time);
  put_u16(p + 16, static_cast<uint16_t>(topic.size()));
  std::memcpy(p + 18, topic.data(), topic.size());
  if (size) std::memcpy(p + 18 + topic.size(), payload, size);
  // One write per record: a crash leaves whole records plus at most one torn one.
  size_t done = 0;
  while (done < total) {
    const ssize_t n = ::write(fd_, p + done, total - done);
    if (n < 0) {
      if (errno == EINTR) continue;
      return Status::io_error(path_ + ": write failed: " + std::strerror(errno));
    }
    done += static_cast<size_t>(n);
  }
  ++records_;
  return Status::ok();
}

Status RecordingWriter::sync() {
  if (::fsync(fd_) != 0) return Status::io_error(path_ + ": fsync failed: " + std::strerror(errno));
  return Status::ok();
}

Result<RecordingReader> RecordingReader::open(const std::string& path) {
  RecordingReader r;
  r.path_ = path;
  r.f_ = std::fopen(path.c_str(), "rb");
  if (!r.f_) return Status::io_error(path + ": cannot open recording: " + std::strerror(errno));
  struct stat st {};
  if (::fstat(fileno(r.f_), &st) == 0) r.size_ = static_cast<uint64_t>(st.st_size);
  unsigned char h[kRecordingHeaderSize];
  if (std::fread(h, 1, sizeof h, r.f_) != sizeof h)
    return Status::parse_error(path + ": not a recording (short header)");
  if (std::memcmp(h, kRecordingMagic, 8) != 0) return Status::parse_error(path + ": not a recording (bad magic)");
  const uint32_t version = get_u32(h + 8);
  if (version != kRecordingVersion) {
    return Status::parse_error(path + ": recording version " + std::to_string(version) +
                               " is not supported (expected 1)");
  }
  const uint32_t kind = get_u32(h + 12);
  if (kind != 1 && kind != 2) return Status::parse_error(path + ": unknown recording kind " + std::to_string(kind));
  r.kind_ = static_cast<RecordingKind>(kind);
  const char* tag = reinterpret_cast<const char*>(h + 24);
  r.profile_.assign(tag, strnlen(tag, 8));
  r.pos_ = kRecordingHeaderSize;
  return r;
}

RecordingReader::RecordingReader(RecordingReader&& o) noexcept
    : f_(o.f_),
      path_(std::move(o.path_)),
      kind_(o.kind_),
      profile_(std::move(o.profile_)),
      size_(o.size_),
      pos_(o.pos_),
      records_(o.records_),
      torn_(o.torn_),
      tail_msg_(std::move(o.tail_msg_)) {
  o.f_ = nullptr;
}
RecordingReader& RecordingReader::operator=(RecordingReader&& o) noexcept {
  if (this != &o) {
    if (f_) std::fclose(f_);
    f_ = o.f_;
    path_ = std::move(o.path_);
    kind_ = o.kind_;
    profile_ = std::move(o.profile_);
    size_ = o.size_;
    pos_ = o.pos_;
    records_ = o.records_;
    torn_ = o.torn_;
    tail_msg_ = std::move(o.tail_msg_);
    o.f_ = nullptr;
  }
  return *this;
}
RecordingReader::~RecordingReader() {
  if (f_) std::fclose(f_);
}

void RecordingReader::rewind() {
  std::fseek(f_, static_cast<long>(kRecordingHeaderSize), SEEK_SET);
  pos_ = kRecordingHeaderSize;
  torn_ = false;
  tail_msg_.clear();
}

bool RecordingReader::next(RecordingFrame* out) {
  if (torn_) return false;
  unsigned char h[18];
  const size_t got = std::fread(h, 1, sizeof h, f_);
  auto tear = [&](const std::string& why) {
    struct stat st {};
    if (::fstat(fileno(f_), &st) == 0) size_ = static_cast<uint64_t>(st.st_size);
    torn_ = true;
    tail_msg_ = path_ + ": torn tail at byte " + std::to_string(pos_) + " (" + std::to_string(size_ - pos_) +
                " bytes ignored: " + why + ")";
    return false;
  };
  if (got == 0) return false;  // clean end
  if (got < sizeof h) return tear("incomplete record header");
  const uint32_t len = get_u32(h);
  const uint32_t crc = get_u32(h + 4);
  const uint16_t tlen = get_u16(h + 16);
  if (len > kMaxRecordPayload) return tear("implausible record length " + std::to_string(len));
  // Never allocate for bytes the file does not have (a torn or corrupt length
  // field must not cost a 256 MB allocation). Re-stat: the file may be growing.
  if (pos_ + sizeof h + tlen + len > size_) {
    struct stat st {};
    if (::fstat(fileno(f_), &st) == 0) size_ = static_cast<uint64_t>(st.st_size);
    if (pos_ + sizeof h + tlen + len > size_) return tear("incomplete record");
  }
  out->topic.resize(tlen);
  out->payload.resize(len);
  if ((tlen && std::fread(out->topic.data(), 1, tlen, f_) != tlen) ||
      (len && std::fread(out->payload.data(), 1, len, f_) != len)) {
    return tear("incomplete record");
  }
  uint32_t c = crc32_ieee(out->topic.data(), tlen);
  c = crc32_ieee(out->payload.data(), len, c);
  if (c != crc) return tear("checksum mismatch");
  out->recv_time = get_f64(h + 8);
  out->offset = pos_;
  pos_ += sizeof h + tlen + len;
  ++records_;
  return true;
}

}  // namespace fgmcal
