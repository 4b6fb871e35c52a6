// The shortest decimal text of a double, as every text format fgmcal writes
// has it (cal files, CSV, HAPI): std::to_chars' text, NaN spelt "nan".
// Thread-safety: pure functions.
#pragma once

#include <cstddef>
#include <string>

namespace fgmcal {

// Shortest decimal that parses back to exactly `v` ("nan", "inf", "-inf").
std::string format_double(double v);
// The same text written at `p` without allocating; returns the end.
// REQUIRES: at least kMaxDoubleChars bytes at p.
inline constexpr size_t kMaxDoubleChars = 32;
char* write_double(char* p, double v);

}  // namespace fgmcal
