# io: file formats (raw and calibrated CSV, component TOML, recordings).
add_library(fgmcal_io
  calibrated_csv.cpp
  components_toml.cpp
  csv_samples.cpp
  recording.cpp
  spin_fit_csv.cpp)
add_library(fgmcal::io ALIAS fgmcal_io)
target_link_libraries(fgmcal_io PUBLIC fgmcal::core PRIVATE tomlplusplus::tomlplusplus fgmcal::options)
fgmcal_layer(fgmcal_io HEADERS calibrated_csv.h components_toml.h csv_samples.h recording.h spin_fit_csv.h)
