#include "fgmcal/fgm_header.h"

#include <cctype>

namespace fgmcal {

std::optional<DataType> parse_data_type(std::string_view s) {
  // Case-insensitive (CSV files write FGL as often as fgl).
  if (s.size() != 3) return std::nullopt;
  char b[3];
  for (int i = 0; i < 3; ++i) b[i] = static_cast<char>(std::tolower(static_cast<unsigned char>(s[i])));
  return kDataTypeNames.parse(std::string_view(b, 3));
}

double sample_rate_for(DataType type, unsigned rate_code) {
  switch (type) {
    case DataType::kFgl:
      return static_cast<double>(1u << (2 + (rate_code & 7u)));
    case DataType::kFgh:
      return 128.0;
    case DataType::kFge:
      return 8.0;
  }
  return 0.0;
}

bool valid_sample_rate(DataType type, double rate_hz) {
  if (type != DataType::kFgl) return rate_hz == sample_rate_for(type, 0);
  for (unsigned code = 0; code < 8; ++code)
    if (rate_hz == sample_rate_for(DataType::kFgl, code)) return true;
  return false;
}

std::optional<FgmHeader> FgmHeader::decode(std::span<const uint8_t> b) {
  if (b.size() != kSize) return std::nullopt;
  FgmHeader h;
  h.apid = static_cast<uint16_t>(((b[0] & 0x07u) << 8) | b[1]);
  h.seconds = (uint32_t{b[6]} << 24) | (uint32_t{b[7]} << 16) | (uint32_t{b[8]} << 8) | b[9];
  h.subseconds = static_cast<uint16_t>((b[10] << 8) | b[11]);
  h.compressed = (b[12] & 0x80u) != 0;
  h.configuration = b[12] & 0x7Fu;
  h.filter_mode = (b[13] >> 6) & 0x3u;
  h.mode = (b[13] >> 2) & 0x3u;
  h.range[0] = (b[14] >> 4) & 0xFu;
  h.range[1] = b[14] & 0xFu;
  h.range[2] = (b[15] >> 4) & 0xFu;
  h.rate_code = b[15] & 0x7u;
  return h;
}

void FgmHeader::encode(uint8_t o[kSize]) const {
  for (size_t i = 0; i < kSize; ++i) o[i] = 0;
  o[0] = static_cast<uint8_t>((apid >> 8) & 0x07u);
  o[1] = static_cast<uint8_t>(apid & 0xFFu);
  o[6] = static_cast<uint8_t>(seconds >> 24);
  o[7] = static_cast<uint8_t>(seconds >> 16);
  o[8] = static_cast<uint8_t>(seconds >> 8);
  o[9] = static_cast<uint8_t>(seconds);
  o[10] = static_cast<uint8_t>(subseconds >> 8);
  o[11] = static_cast<uint8_t>(subseconds);
  o[12] = static_cast<uint8_t>((compressed ? 0x80u : 0u) | (configuration & 0x7Fu));
  o[13] = static_cast<uint8_t>(((filter_mode & 3u) << 6) | ((mode & 3u) << 2));
  o[14] = static_cast<uint8_t>(((range[0] & 0xFu) << 4) | (range[1] & 0xFu));
  o[15] = static_cast<uint8_t>(((range[2] & 0xFu) << 4) | (rate_code & 7u));
}

}  // namespace fgmcal
