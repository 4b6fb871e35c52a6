find_package(GTest REQUIRED)
include(GoogleTest)

add_executable(fgmcal_core_tests
  core/cal_builder_test.cpp
  core/cal_file_test.cpp
  core/cal_math_test.cpp
  core/calibrator_test.cpp
  core/fgm_header_test.cpp
  core/iso_time_test.cpp
  core/kernel_test.cpp
  core/spsc_ring_test.cpp
  support/alloc_counter.cpp)
target_link_libraries(fgmcal_core_tests PRIVATE fgmcal::core GTest::gtest_main fgmcal::options)
gtest_discover_tests(fgmcal_core_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS core)

add_executable(fgmcal_io_tests
  io/components_toml_test.cpp
  io/csv_samples_test.cpp)
target_link_libraries(fgmcal_io_tests PRIVATE fgmcal::io GTest::gtest_main fgmcal::options)
target_compile_definitions(fgmcal_io_tests PRIVATE FGMCAL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
gtest_discover_tests(fgmcal_io_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS io)

# End-to-end: the real fgmcal binary against an independent Python
# implementation of CALIBRATION.md (Debian's python3-numpy).
add_test(NAME tool.fgmcal_cli COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/tool/test_fgmcal_cli.py
  $<TARGET_FILE:fgmcal> ${PROJECT_SOURCE_DIR})
set_tests_properties(tool.fgmcal_cli PROPERTIES LABELS tool TIMEOUT 300)
