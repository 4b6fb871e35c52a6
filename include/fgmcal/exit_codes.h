// The exit codes of every fgmcal program, one table (README "Exit codes"):
//   0 success (also --help, --version)
//   1 runtime failure: a socket that cannot be bound or connected, a file
//     that cannot be read or written, input data that cannot be calibrated
//   2 usage or configuration error: an unknown or malformed flag, a bad
//     configuration key or value
// Thread-safety: constants.
#pragma once

namespace fgmcal {

inline constexpr int kExitOk = 0;
inline constexpr int kExitRuntime = 1;
inline constexpr int kExitUsage = 2;

}  // namespace fgmcal

// CLI11_PARSE with the table's code: CLI11's own (105 for a bad value, 109
// for an extra argument, ...) would make scripts special-case each tool.
// REQUIRES: used in main(), with <CLI/CLI.hpp> included.
#define FGMCAL_CLI_PARSE(app, argc, argv)                                                  \
  try {                                                                                    \
    (app).parse((argc), (argv));                                                           \
  } catch (const CLI::ParseError& fgmcal_parse_error) {                                    \
    return (app).exit(fgmcal_parse_error) == 0 ? ::fgmcal::kExitOk : ::fgmcal::kExitUsage; \
  }
