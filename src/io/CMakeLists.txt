# io: file formats and the offline pipelines (CSV, component TOML, recordings).
add_library(fgmcal_io
  calibrated_csv.cpp
  components_toml.cpp
  csv_apply.cpp
  csv_samples.cpp
  recording.cpp)
add_library(fgmcal::io ALIAS fgmcal_io)
target_link_libraries(fgmcal_io PUBLIC fgmcal::core PRIVATE tomlplusplus::tomlplusplus fgmcal::options)
fgmcal_layer(fgmcal_io HEADERS calibrated_csv.h components_toml.h csv_apply.h csv_samples.h recording.h)
