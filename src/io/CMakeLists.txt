# io: file formats (raw and calibrated CSV, component TOML, recordings, the
# mission's L1 FGM CDF in and the L2-like ISTP CDF out over fgmcal::cdf, the
# spin-harmonic tables' files and the shadow intervals).
add_library(fgmcal_io
  calibrated_csv.cpp
  components_toml.cpp
  csv_samples.cpp
  csv_sample_reader.cpp
  recording.cpp
  spin_fit_csv.cpp
  l1_fgm.cpp
  l2_cdf.cpp
  spin_fit_cdf.cpp
  attitude_file.cpp
  state_cdf.cpp
  spin_harmonic_source.cpp)
add_library(fgmcal::io ALIAS fgmcal_io)
target_link_libraries(fgmcal_io PUBLIC fgmcal::core fgmcal::cdf fgmcal::products fgmcal::mission PRIVATE tomlplusplus::tomlplusplus fgmcal::options)
fgmcal_layer(fgmcal_io HEADERS calibrated_csv.h components_toml.h csv_samples.h recording.h spin_fit_csv.h l1_fgm.h l2_cdf.h spin_fit_cdf.h attitude_file.h state_cdf.h spin_harmonic_source.h)
