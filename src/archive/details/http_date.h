// HTTP-dates (RFC 9110 section 5.6.7), written and read without the locale
// (strftime's and strptime's day and month names follow it; HTTP's are always
// English): one pair for the HAPI server's and the tree's Last-Modified, Date
// and conditional requests. Defined in tree_http.cpp.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

namespace fgmcal::details {

// `unix_s` as an IMF-fixdate (Sun, 06 Nov 1994 08:49:37 GMT).
std::string http_date(int64_t unix_s);

// An HTTP-date in any of the three forms a recipient must accept (IMF-fixdate,
// RFC 850, asctime) as unix seconds; nullopt for anything else.
std::optional<int64_t> parse_http_date(std::string_view text);

}  // namespace fgmcal::details
