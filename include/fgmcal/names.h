// NameTable<E, N>: the one declaration of an enum's names. Parsing (config
// keys, CLI flags, CSV columns), printing (logs, stats, file headers), the
// CLI's allowed values and the "one of ..." of an error message all read the
// same table, so a name added or renamed changes everywhere at once.
// Also the tables of names shared by the programs: on/off switches and log
// levels.
// Thread-safety: constants and pure functions.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace fgmcal {

template <typename E>
struct EnumName {
  E value;
  const char* name;
};

// REQUIRES: every value of E that can occur has an entry; a value may have
// more than one (aliases accepted on input), its first entry is the one printed.
template <typename E, size_t N>
struct NameTable {
  std::array<EnumName<E>, N> entries;

  // The value named exactly `s`, or nullopt.
  constexpr std::optional<E> parse(std::string_view s) const {
    for (const EnumName<E>& e : entries)
      if (s == e.name) return e.value;
    return std::nullopt;
  }
  // The name of `v` ("?" for a value without an entry).
  constexpr const char* name(E v) const {
    for (const EnumName<E>& e : entries)
      if (e.value == v) return e.name;
    return "?";
  }
  // Every accepted name, in table order (CLI::IsMember's list).
  std::vector<std::string> names() const {
    std::vector<std::string> out;
    for (const EnumName<E>& e : entries) out.emplace_back(e.name);
    return out;
  }
  // "a | b | c" (help texts) or, with sep = ", " and last = " or ", "a, b or c".
  std::string choices(std::string_view sep = " | ", std::string_view last = " | ") const {
    std::string out;
    for (size_t i = 0; i < N; ++i) {
      if (i) out += i + 1 == N ? last : sep;
      out += entries[i].name;
    }
    return out;
  }
};

// An on/off switch as the CLI spells it (--dac-correction on|off, --spin-tone on|off).
inline constexpr NameTable<bool, 2> kSwitchNames{{{{true, "on"}, {false, "off"}}}};

// Log levels: spdlog's names (spdlog::level::from_str reads them), for every
// program's --log-level and fgmcald's log.level; "warning" is accepted for warn.
enum class LogLevel : uint8_t { kTrace, kDebug, kInfo, kWarn, kError, kCritical, kOff };
inline constexpr NameTable<LogLevel, 8> kLogLevelNames{{{{LogLevel::kTrace, "trace"},
                                                         {LogLevel::kDebug, "debug"},
                                                         {LogLevel::kInfo, "info"},
                                                         {LogLevel::kWarn, "warn"},
                                                         {LogLevel::kWarn, "warning"},
                                                         {LogLevel::kError, "error"},
                                                         {LogLevel::kCritical, "critical"},
                                                         {LogLevel::kOff, "off"}}}};

}  // namespace fgmcal
