#include "fgmcal/reject.h"

namespace fgmcal {

const char* reject_name(Reject r) {
  switch (r) {
    case Reject::kMalformed:
      return "malformed";
    case Reject::kTooManyParts:
      return "too_many_parts";
    case Reject::kUnknownProbe:
      return "unknown_probe";
    case Reject::kNoCal:
      return "no_cal";
    case Reject::kLengthMismatch:
      return "length_mismatch";
    case Reject::kEmpty:
      return "empty";
    case Reject::kBadTime:
      return "bad_time";
    case Reject::kBadRate:
      return "bad_rate";
    case Reject::kBadHeader:
      return "bad_header";
    case Reject::kBadField:
      return "bad_field";
    case Reject::kOversized:
      return "oversized";
    case Reject::kAccepted:
      break;
  }
  return "?";
}

}  // namespace fgmcal
