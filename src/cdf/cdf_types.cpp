// The CDF data types (CDF.md s.5 "Data types": code and bytes).
#include "fgmcal/cdf.h"

namespace fgmcal::cdf {

size_t type_size(int32_t t) {
  switch (t) {
    case 1:
    case 11:
    case 41:
    case 51:
    case 52:
      return 1;
    case 2:
    case 12:
      return 2;
    case 4:
    case 14:
    case 21:
    case 44:
      return 4;
    case 8:
    case 22:
    case 31:
    case 33:
    case 45:
      return 8;
    case 32:
      return 16;
    default:
      return 0;
  }
}

std::string type_name(int32_t t) {
  switch (t) {
    case 1:
      return "CDF_INT1";
    case 2:
      return "CDF_INT2";
    case 4:
      return "CDF_INT4";
    case 8:
      return "CDF_INT8";
    case 11:
      return "CDF_UINT1";
    case 12:
      return "CDF_UINT2";
    case 14:
      return "CDF_UINT4";
    case 21:
      return "CDF_REAL4";
    case 22:
      return "CDF_REAL8";
    case 31:
      return "CDF_EPOCH";
    case 32:
      return "CDF_EPOCH16";
    case 33:
      return "CDF_TIME_TT2000";
    case 41:
      return "CDF_BYTE";
    case 44:
      return "CDF_FLOAT";
    case 45:
      return "CDF_DOUBLE";
    case 51:
      return "CDF_CHAR";
    case 52:
      return "CDF_UCHAR";
    default:
      return "type " + std::to_string(t);
  }
}

uint64_t Variable::values_per_record() const {
  uint64_t n = static_cast<uint64_t>(num_elems);
  for (int32_t d : dims) n *= static_cast<uint64_t>(d);
  return n;
}

}  // namespace fgmcal::cdf
