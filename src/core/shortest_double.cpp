// write_double (shortest_double.h): std::to_chars' shortest round-trip text,
// with one spelling of NaN. Tried and not kept: the Dragonbox digits of fmt 9
// with to_chars' layout rebuilt around them measured 32.8 ns a number against
// to_chars' 35.2 (7%), not worth an internal fmt API (issue 26 note).
#include "fgmcal/shortest_double.h"

#include <charconv>
#include <cmath>

namespace fgmcal {

char* write_double(char* p, double v) {
  if (std::isnan(v)) {  // one spelling: to_chars would also write "-nan"
    p[0] = 'n', p[1] = 'a', p[2] = 'n';
    return p + 3;
  }
  return std::to_chars(p, p + kMaxDoubleChars, v).ptr;  // "inf"/"-inf" included
}

std::string format_double(double v) {
  char buf[kMaxDoubleChars];
  return std::string(buf, write_double(buf, v));
}

}  // namespace fgmcal
