# core: the calibration (cal files, cal-file creation, the SIMD kernel, DAC and
# spin tone). Eigen only: no ZeroMQ, protobuf, spdlog or files beyond the cal
# file and DAC table loaders.
add_library(fgmcal_core
  cal_builder.cpp
  cal_file.cpp
  cal_math.cpp
  calibrator.cpp
  dac_correction.cpp
  spin_tone.cpp
  sim_chain.cpp
  fgm_header.cpp
  iso_time.cpp
  kernel.cpp)
add_library(fgmcal::core ALIAS fgmcal_core)
target_include_directories(fgmcal_core PUBLIC ${PROJECT_SOURCE_DIR}/include
  PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated ${CMAKE_CURRENT_SOURCE_DIR})
# The shipped DAC table is the built-in default: one source for both.
set(FGMCAL_DAC_TABLE_FILE ${PROJECT_SOURCE_DIR}/deploy/dac/thm_fgm_dac_corrections.txt)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${FGMCAL_DAC_TABLE_FILE})
file(READ ${FGMCAL_DAC_TABLE_FILE} FGMCAL_DAC_TABLE_TEXT)
configure_file(dac_table_builtin.h.in ${CMAKE_CURRENT_BINARY_DIR}/generated/dac_table_builtin.h @ONLY)
find_package(Threads REQUIRED)
target_link_libraries(fgmcal_core PUBLIC Eigen3::Eigen PRIVATE Threads::Threads fgmcal::options)
fgmcal_layer(fgmcal_core HEADERS
  cal_builder.h cal_file.h cal_math.h calibrator.h check.h dac_correction.h exit_codes.h fgm_header.h
  sample_views.h
  host_port.h iso_time.h names.h probe.h sim_chain.h spin_tone.h status.h version.h)
