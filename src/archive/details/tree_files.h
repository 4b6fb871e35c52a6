// The daily L2 tree (ROOT/thP/l2/fgm/YYYY/thP_l2_fgm_YYYYMMDD_v01.cdf)
// served read-only at /themis/ by the HAPI server's front end, as a static
// web server does it, for SPEDAS's downloaders: pyspedas
// (pyspedas/utilities/download.py) and IDL (spd_download) list a directory
// by the <a href="..."> links of its HTML index and fetch each file with
// If-Modified-Since. tree_files.cpp resolves paths and answers; tree_http.cpp
// holds the RFC 9110 pieces (dates, ranges, entity tags) and the path
// encodings. Private to the archive.
#pragma once

#include <httplib.h>

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

#include "details/http_date.h"

namespace fgmcal::details {

// Answers a GET or HEAD of /themis or /themis/... from the tree at `root`:
// req.target is percent-decoded here once (req.path is not used, so one
// decoding decides both the checks and the file). Nothing outside `root`,
// no symlink, no dot-file and no .part file is ever listed or served (404).
void serve_tree(const std::string& root, const httplib::Request& req, httplib::Response& res);

struct ByteRange {
  uint64_t first = 0, last = 0;  // inclusive
};
enum class RangeAnswer { kWhole, kPart, kUnsatisfiable };

// Section 14.2: a Range header's value against a representation of `size`
// bytes. kWhole when it is to be ignored (another unit, a syntax error) or
// names several ranges (answered whole, which section 14.2 allows); kPart
// with *out the one range, clamped to the representation; kUnsatisfiable
// when none of its ranges is (section 14.1.1: 416).
RangeAnswer select_range(std::string_view value, uint64_t size, ByteRange* out);

// Section 13.1.1/13.1.2: whether the entity-tag list `list` (not "*") holds
// `etag`, by the weak comparison when `weak`, else the strong one.
bool etag_listed(std::string_view list, std::string_view etag, bool weak);

// RFC 3986 section 2.1: each %XX replaced by its byte; nullopt for a '%' not
// followed by two hex digits.
std::optional<std::string> percent_decode(std::string_view text);

// Every byte but the unreserved ones and '/' as %XX: a path safe to put in a
// Location header or an href (no CR, LF, quote or space can remain).
std::string percent_encode_path(std::string_view path);

// &, <, >, " and ' as character references.
std::string html_escape(std::string_view text);

}  // namespace fgmcal::details
