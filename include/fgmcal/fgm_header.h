// FgmHeader: the 16-byte FGM packet header, decoded as the mission software does.
//
//   bytes 0-5  CCSDS primary header (11-bit APID: FGL 0x460, FGH 0x461)
//   bytes 6-9  seconds (big endian), bytes 10-11 subseconds (1/65536 s)
//   byte 12    bit 7 compression, bits 0-6 configuration
//   byte 13    filter mode bits 7-6, mode bits 3-2 (0 = standard closed loop)
//   byte 14    range x (high nibble), range y (low nibble)
//   byte 15    range z (high nibble), rate code bits 0-2
// Thread-safety: plain value type.
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string_view>

#include "fgmcal/names.h"

namespace fgmcal {

enum class DataType : uint8_t { kFgl = 0, kFgh = 1, kFge = 2 };
inline constexpr NameTable<DataType, 3> kDataTypeNames{
    {{{DataType::kFgl, "fgl"}, {DataType::kFgh, "fgh"}, {DataType::kFge, "fge"}}}};

// Returns true iff `rate_hz` is one the mission's FGM can produce for `type`:
// FGL 4..512 Hz in powers of two (2^(2 + rate code)), FGH 128 Hz, FGE 8 Hz.
bool valid_sample_rate(DataType type, double rate_hz);

// "fgl" / "fgh" / "fge" (case-insensitive) or nullopt.
std::optional<DataType> parse_data_type(std::string_view s);
inline const char* data_type_name(DataType t) {
  return kDataTypeNames.name(t);
}

// Sample rate of a data type: FGL 2^(2+rate_code) Hz (4..512), FGH 128, FGE 8.
double sample_rate_for(DataType type, unsigned rate_code);

struct FgmHeader {
  static constexpr size_t kSize = 16;

  uint16_t apid = 0;
  uint32_t seconds = 0;
  uint16_t subseconds = 0;
  bool compressed = false;
  uint8_t configuration = 0;
  uint8_t filter_mode = 0;
  uint8_t mode = 0;
  uint8_t range[3] = {0, 0, 0};
  uint8_t rate_code = 0;

  // Decodes `bytes`; returns nullopt iff bytes.size() != 16.
  static std::optional<FgmHeader> decode(std::span<const uint8_t> bytes);
  // Inverse of decode (CCSDS fields other than the APID are zero).
  void encode(uint8_t out[kSize]) const;
};

}  // namespace fgmcal
