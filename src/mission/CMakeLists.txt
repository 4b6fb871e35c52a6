# mission: the mission's default processing beyond the document
# (MISSION_PROCESSING.md sections 2, 3, 6): the DAC non-linearity correction,
# the spin-tone removal (the mission's batch algorithm and the daemon's live
# estimate), next the spin harmonics. Pure computation over calibrated or raw
# series; files only for the DAC table.
add_library(fgmcal_mission
  dac_correction.cpp
  spin_tone_fit.cpp
  spin_tone_batch.cpp
  spin_tone_live.cpp
  spin_harmonics.cpp)
add_library(fgmcal::mission ALIAS fgmcal_mission)
target_include_directories(fgmcal_mission
  PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated ${CMAKE_CURRENT_SOURCE_DIR})
# The shipped DAC table is the built-in default: one source for both.
set(FGMCAL_DAC_TABLE_FILE ${PROJECT_SOURCE_DIR}/deploy/dac/thm_fgm_dac_corrections.txt)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${FGMCAL_DAC_TABLE_FILE})
file(READ ${FGMCAL_DAC_TABLE_FILE} FGMCAL_DAC_TABLE_TEXT)
configure_file(dac_table_builtin.h.in ${CMAKE_CURRENT_BINARY_DIR}/generated/dac_table_builtin.h @ONLY)
find_package(Threads REQUIRED)
target_link_libraries(fgmcal_mission PUBLIC fgmcal::core PRIVATE Threads::Threads fgmcal::options)
fgmcal_layer(fgmcal_mission HEADERS dac_correction.h spin_harmonics.h spin_tone.h)
