// CdfWriter's state per variable and attribute, shared by the streaming part
// (cdf_writer.cpp) and the descriptors written at close (cdf_descriptors.cpp).
#pragma once

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "fgmcal/cdf_writer.h"

namespace fgmcal::cdf {

struct CdfWriter::Var {
  std::string name;
  Type type;
  std::vector<int32_t> dims;
  bool record_varying;
  int32_t num_elems;
  uint64_t rec_bytes;
  std::vector<uint8_t> pending;  // records not yet in a VVR
  int64_t records = 0;           // appended so far
  struct Block {
    int32_t first, last;
    uint64_t offset;
  };
  std::vector<Block> blocks;
};

struct CdfWriter::Attr {
  std::string name;
  bool global;
  std::vector<AttrValue> g_entries;                  // global: entry i
  std::vector<std::pair<int, AttrValue>> z_entries;  // variable: (zVariable number, value)
};

}  // namespace fgmcal::cdf
