// Loading CalComponents from a pre-flight component file (TOML).
//
// A value the document leaves illegible or does not print is the string
// "missing: <why>" in the file; loading refuses to build from it and names
// the key, so the user must supply it (--set key=value or an overlay file)
// rather than have one invented.
// Thread-safety: pure functions.
#pragma once

#include <string>
#include <vector>

#include "fgmcal/cal_builder.h"
#include "fgmcal/status.h"

namespace fgmcal {

enum class Boom { kStowed, kDeployed };

struct ComponentSources {
  std::string path;                   // the component file
  std::vector<std::string> overlays;  // TOML files merged over it, in order
  std::vector<std::string> sets;      // "dotted.key=TOML value", applied last
  Boom boom = Boom::kDeployed;
  bool has_time = false;
  double time = 0.0;  // overrides the file's `time`
};

struct LoadedComponents {
  CalComponents components;
  std::string probe;
  std::vector<std::string> provenance;  // "key = value (from overlay X)" lines
};

// Returns the components or an error naming the file and key.
Result<LoadedComponents> load_components(const ComponentSources& src);

// `fgmcal build`'s output: a comment naming the probe, `generated_by`, the
// file and the boom state, the provenance lines, then the record built from
// the components. The text is parsed back before it is returned (a failure
// there is a builder bug, reported as such).
Result<std::string> built_cal_record_text(const ComponentSources& src, const std::string& generated_by);

}  // namespace fgmcal
