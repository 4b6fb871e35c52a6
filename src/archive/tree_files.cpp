// The tree at /themis/ (details/tree_files.h): a request's path checked and
// opened beneath the root, a directory's HTML index, a file's conditional,
// ranged and streamed answer.
//
// Snapshot safety: fgmcal writes NAME.part and renames it over NAME, so a
// file is opened once and everything is taken from that descriptor: fstat
// gives Content-Length, ETag and Last-Modified, and the body is read from it
// (pread) as it is sent. A rename during the download leaves the reader on
// the old inode: the client gets one whole version, never a mix.
#include "details/tree_files.h"

#include <dirent.h>
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <ctime>
#include <memory>
#include <utility>
#include <vector>

namespace fgmcal::details {
namespace {

// One open descriptor, closed with its last owner (the response's provider
// holds it until the body is sent or the response is dropped).
class OpenFd {
 public:
  explicit OpenFd(int fd) : fd_(fd) {}
  OpenFd(OpenFd&& o) noexcept : fd_(o.release()) {}
  ~OpenFd() {
    if (fd_ >= 0) ::close(fd_);
  }
  OpenFd(const OpenFd&) = delete;
  OpenFd& operator=(const OpenFd&) = delete;
  int get() const { return fd_; }
  int release() { return std::exchange(fd_, -1); }

 private:
  int fd_;
};

constexpr std::string_view kMount = "/themis";

// A request's place in the tree: its decoded segments below the root, and
// whether it ended in '/'.
struct TreePath {
  std::vector<std::string> segments;
  bool slash = false;
  std::string joined() const {  // "/themis/a/b" (decoded)
    std::string p(kMount);
    for (const std::string& s : segments) p += "/" + s;
    return p;
  }
};

// A name the tree never lists or serves: "." and ".." (and every dot-file:
// nothing of the tree's is one), a file being written (.part), and names no
// file system path segment can hold safely here (NUL, '\').
bool hidden(std::string_view name) {
  return name.empty() || name.front() == '.' || (name.size() >= 5 && name.substr(name.size() - 5) == ".part") ||
         name.find('\0') != std::string_view::npos || name.find('\\') != std::string_view::npos;
}

// The target's path decoded once, split and checked; nullopt when it names
// nothing the tree could serve (a bad escape, an empty, dot or .part segment,
// NUL, backslash): such requests are answered 404 without touching the disk.
std::optional<TreePath> tree_path(const std::string& target) {
  const std::optional<std::string> path = percent_decode(std::string_view(target).substr(0, target.find('?')));
  if (!path || path->compare(0, kMount.size(), kMount) != 0) return std::nullopt;
  std::string_view rest = std::string_view(*path).substr(kMount.size());
  TreePath t;
  if (rest.empty()) return t;  // "/themis": a directory without its slash
  if (rest.front() != '/') return std::nullopt;
  rest.remove_prefix(1);
  t.slash = true;
  if (rest.empty()) return t;  // "/themis/": the root's index
  t.slash = rest.back() == '/';
  if (t.slash) rest.remove_suffix(1);
  while (true) {  // every segment, the last one too, must be a name ("a//b", "a//" are not)
    const size_t cut = rest.find('/');
    const std::string_view seg = rest.substr(0, cut);
    if (hidden(seg)) return std::nullopt;
    t.segments.emplace_back(seg);
    if (cut == std::string_view::npos) return t;
    rest.remove_prefix(cut + 1);
  }
}

// Opens the segments one at a time, each relative to the directory opened
// before it and with O_NOFOLLOW: a symlink anywhere below the root (pointing
// in or out) is not followed, and renaming directories meanwhile cannot lead
// the walk outside, as a checked-then-opened path string could. The root
// itself is the operator's and may be a symlink. -1 when anything fails.
int open_beneath(const std::string& root, const std::vector<std::string>& segments) {
  int fd = ::open(root.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  for (size_t i = 0; fd >= 0 && i < segments.size(); ++i) {
    // The last one may be a file: O_NONBLOCK so that a FIFO there cannot hang
    // the thread in open (it is then refused as not a regular file).
    const int flags = O_RDONLY | O_NOFOLLOW | O_CLOEXEC | (i + 1 < segments.size() ? O_DIRECTORY : O_NONBLOCK);
    const int next = ::openat(fd, segments[i].c_str(), flags);
    ::close(fd);
    fd = next;
  }
  return fd;
}

void not_found(httplib::Response& res) {
  res.status = 404;
  res.set_content("not found\n", "text/plain");
}

// Apache's plain index: one <a href="NAME"> a line, directories with their
// '/', sorted, and the parent as an absolute path. The line form is what IDL
// reads (spd_download_extract.pro matches <a [^>]*href="..."> line by line;
// file_http_copy.pro's older reader wants <a href=" exactly), the bare name
// is what pyspedas keeps (download.py LinkParser: the href's last '/' part),
// and an absolute parent link is one both leave out of a file listing.
void send_index(OpenFd dir_fd, const TreePath& t, httplib::Response& res) {
  DIR* d = ::fdopendir(dir_fd.get());
  if (!d) return not_found(res);
  dir_fd.release();
  std::vector<std::string> names;
  while (const dirent* e = ::readdir(d)) {
    const std::string_view name = e->d_name;
    struct stat st {};
    if (hidden(name) || ::fstatat(::dirfd(d), e->d_name, &st, AT_SYMLINK_NOFOLLOW) != 0) continue;
    if (S_ISDIR(st.st_mode))
      names.push_back(std::string(name) + "/");
    else if (S_ISREG(st.st_mode))
      names.emplace_back(name);
  }
  ::closedir(d);
  std::sort(names.begin(), names.end());
  const std::string title = html_escape(t.joined() + "/");
  std::string html = "<!DOCTYPE html>\n<html>\n<head>\n<title>Index of " + title +
                     "</title>\n</head>\n<body>\n<h1>Index of " + title + "</h1>\n<ul>\n";
  if (!t.segments.empty()) {
    TreePath up = t;
    up.segments.pop_back();
    html += "<li><a href=\"" + html_escape(percent_encode_path(up.joined() + "/")) + "\">Parent Directory</a></li>\n";
  }
  for (const std::string& n : names)
    html += "<li><a href=\"" + html_escape(percent_encode_path(n)) + "\">" + html_escape(n) + "</a></li>\n";
  html += "</ul>\n</body>\n</html>\n";
  res.set_header("Cache-Control", "no-cache");  // the tree grows live
  res.set_content(html, "text/html; charset=utf-8");
}

// RFC 9110 section 13.2.2's order: If-Match, If-Unmodified-Since (412 when
// they fail), If-None-Match, and If-Modified-Since only without it (304).
// Returns the status to answer, or 0 to go on.
int preconditions(const httplib::Request& req, const std::string& etag, int64_t mtime) {
  if (req.has_header("If-Match")) {
    const std::string v = req.get_header_value("If-Match");
    if (v != "*" && !etag_listed(v, etag, false)) return 412;
  } else if (req.has_header("If-Unmodified-Since")) {
    const auto since = parse_http_date(req.get_header_value("If-Unmodified-Since"));
    if (since && mtime > *since) return 412;
  }
  if (req.has_header("If-None-Match")) {
    const std::string v = req.get_header_value("If-None-Match");
    if (v == "*" || etag_listed(v, etag, true)) return 304;  // only GET and HEAD reach here
  } else if (req.has_header("If-Modified-Since")) {
    const auto since = parse_http_date(req.get_header_value("If-Modified-Since"));
    if (since && mtime <= *since) return 304;
  }
  return 0;
}

// Section 13.1.5: a Range counts only while If-Range (if any) names the
// current version: its strong ETag, or exactly its Last-Modified.
bool if_range_holds(const httplib::Request& req, const std::string& etag, int64_t mtime) {
  if (!req.has_header("If-Range")) return true;
  const std::string v = req.get_header_value("If-Range");
  if (!v.empty() && (v.front() == '"' || v.rfind("W/", 0) == 0)) return v == etag;
  const auto date = parse_http_date(v);
  return date && *date == mtime;
}

std::string content_type(const std::string& name) {
  // SPDF serves its CDF files as application/x-cdf (no type is registered for CDF).
  if (name.size() > 4 && name.compare(name.size() - 4, 4, ".cdf") == 0) return "application/x-cdf";
  if (name.size() > 4 && name.compare(name.size() - 4, 4, ".txt") == 0) return "text/plain";
  return "application/octet-stream";
}

void send_file(OpenFd file, const struct stat& st, int64_t now, const std::string& name, const httplib::Request& req,
               httplib::Response& res) {
  const auto size = static_cast<uint64_t>(st.st_size);
  // Section 8.8.2.1: never later than the response's Date.
  const int64_t mtime = std::min<int64_t>(st.st_mtim.tv_sec, now);
  // Strong (section 8.8.3): a renamed-in file is a new inode, a rewrite
  // changes size or mtime (nanoseconds).
  char tag[80];
  std::snprintf(tag, sizeof tag, "\"%llx-%llx-%llx\"", static_cast<unsigned long long>(st.st_ino),
                static_cast<unsigned long long>(size),
                static_cast<unsigned long long>(st.st_mtim.tv_sec) * 1000000000ull +
                    static_cast<unsigned long long>(st.st_mtim.tv_nsec));
  const std::string etag = tag;
  res.set_header("ETag", etag);
  res.set_header("Last-Modified", http_date(mtime));
  res.set_header("Accept-Ranges", "bytes");
  if (const int status = preconditions(req, etag, mtime)) {
    res.status = status;
    if (status == 412) res.set_content("precondition failed\n", "text/plain");
    return;
  }
  ByteRange r{0, size - 1};
  RangeAnswer ra = RangeAnswer::kWhole;
  // Section 14.2: ranges are defined for GET only (HEAD is told the whole).
  if (req.method == "GET" && req.has_header("Range") && if_range_holds(req, etag, mtime))
    ra = select_range(req.get_header_value("Range"), size, &r);
  if (ra == RangeAnswer::kUnsatisfiable) {
    res.status = 416;
    res.set_header("Content-Range", "bytes */" + std::to_string(size));
    res.set_content("range not satisfiable\n", "text/plain");
    return;
  }
  uint64_t first = 0, length = size;
  if (ra == RangeAnswer::kPart) {
    res.status = 206;
    res.set_header("Content-Range",
                   "bytes " + std::to_string(r.first) + "-" + std::to_string(r.last) + "/" + std::to_string(size));
    first = r.first;
    length = r.last - r.first + 1;
  }
  (void)::posix_fadvise(file.get(), static_cast<off_t>(first), static_cast<off_t>(length), POSIX_FADV_SEQUENTIAL);
  auto fd = std::make_shared<OpenFd>(file.release());
  // Streamed (files can be hundreds of MB): read as the socket takes it. A
  // file that came up short (truncated in place, a read error) fails the
  // response, and the connection closes before its announced length.
  res.set_content_provider(length, content_type(name), [fd, first](size_t, size_t len, httplib::DataSink& sink) {
    std::vector<char> buf(std::min<size_t>(len, size_t{1} << 18));
    for (size_t done = 0; done < len;) {
      const ssize_t n =
          ::pread(fd->get(), buf.data(), std::min(buf.size(), len - done), static_cast<off_t>(first + done));
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0 || !sink.write(buf.data(), static_cast<size_t>(n))) return false;
      done += static_cast<size_t>(n);
    }
    return true;
  });
}

}  // namespace

void serve_tree(const std::string& root, const httplib::Request& req, httplib::Response& res) {
  const int64_t now = static_cast<int64_t>(std::time(nullptr));
  res.set_header("Date", http_date(now));  // section 6.6.1: an origin server with a clock sends it
  const std::optional<TreePath> t = tree_path(req.target);
  if (!t) return not_found(res);
  OpenFd fd(open_beneath(root, t->segments));
  struct stat st {};
  if (fd.get() < 0 || ::fstat(fd.get(), &st) != 0) return not_found(res);
  if (S_ISDIR(st.st_mode)) {
    if (t->slash) return send_index(std::move(fd), *t, res);
    // As Apache does: a directory is named with its slash, so its index's
    // relative links resolve inside it. Only the encoded path goes into
    // Location (no byte of the request can split the header).
    res.status = 301;
    res.set_header("Location", percent_encode_path(t->joined() + "/"));
    return;
  }
  if (!S_ISREG(st.st_mode) || t->slash) return not_found(res);
  send_file(std::move(fd), st, now, t->segments.back(), req, res);
}

}  // namespace fgmcal::details
