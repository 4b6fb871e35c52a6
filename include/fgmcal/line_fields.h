// The text fields of the line-oriented files fgmcal reads (cal files, the DAC
// table, CSV, the attitude file): a whitespace tokenizer (fields separated by
// spaces, tabs and CRs, so CRLF line ends need no special case), trimming and
// number parsing.
#pragma once

#include <charconv>
#include <string_view>

#include "fgmcal/status.h"

namespace fgmcal::details {

// `s` without leading blanks and tabs and trailing blanks, tabs and CRs.
inline std::string_view trim_blanks(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r')) s.remove_suffix(1);
  return s;
}

// Returns true iff all of `s` is a number (an optional leading '+', as CSV
// writers put it, then from_chars' form; "inf" and "nan" included).
inline bool parse_double(std::string_view s, double* v) {
  if (!s.empty() && s[0] == '+') s.remove_prefix(1);
  if (s.empty()) return false;
  const auto [p, ec] = std::from_chars(s.data(), s.data() + s.size(), *v);
  return ec == std::errc() && p == s.data() + s.size();
}

// Calls fn(line, line_number) for every '\n'-separated line of `text`
// (numbered from 1); stops at, and returns, the first error fn returns.
template <typename Fn>
Status for_each_line(std::string_view text, Fn&& fn) {
  size_t pos = 0, line_no = 0;
  while (pos < text.size()) {
    size_t end = text.find('\n', pos);
    if (end == std::string_view::npos) end = text.size();
    if (Status st = fn(text.substr(pos, end - pos), ++line_no); !st.is_ok()) return st;
    pos = end + 1;
  }
  return Status::ok();
}

// Calls fn(field) for every field of `line`, in order.
template <typename Fn>
void for_each_field(std::string_view line, Fn&& fn) {
  auto sep = [](char c) { return c == ' ' || c == '\t' || c == '\r'; };
  size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && sep(line[i])) ++i;
    if (i >= line.size()) break;
    size_t j = i;
    while (j < line.size() && !sep(line[j])) ++j;
    fn(line.substr(i, j - i));
    i = j;
  }
}

}  // namespace fgmcal::details
