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
  core/sim_chain_test.cpp
  core/contracts_test.cpp
  core/names_test.cpp
  core/thread_pool_test.cpp core/part_file_test.cpp
  core/reload_watcher_test.cpp
  core/async_writer_test.cpp
  core/host_port_test.cpp
  support/alloc_counter.cpp)
target_link_libraries(fgmcal_core_tests PRIVATE fgmcal::core GTest::gtest_main fgmcal::options)
# The core's own headers (the kernel) are visible to its tests only.
target_include_directories(fgmcal_core_tests PRIVATE ${PROJECT_SOURCE_DIR}/src/core)
target_compile_definitions(fgmcal_core_tests PRIVATE FGMCAL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
gtest_discover_tests(fgmcal_core_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS core)

add_executable(fgmcal_mission_tests
  mission/dac_correction_test.cpp
  mission/spin_harmonics_test.cpp
  mission/spin_tone_test.cpp
  support/alloc_counter.cpp)
target_link_libraries(fgmcal_mission_tests PRIVATE fgmcal::mission GTest::gtest_main fgmcal::options)
target_compile_definitions(fgmcal_mission_tests PRIVATE FGMCAL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
gtest_discover_tests(fgmcal_mission_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS mission)

add_executable(fgmcal_products_tests
  products/coordinates_test.cpp
  products/spin_fit_test.cpp
  support/alloc_counter.cpp)
target_link_libraries(fgmcal_products_tests PRIVATE fgmcal::products GTest::gtest_main fgmcal::options)
target_include_directories(fgmcal_products_tests PRIVATE ${PROJECT_SOURCE_DIR}/tests/support)
gtest_discover_tests(fgmcal_products_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS products)

add_executable(fgmcal_offline_tests offline/dac_stream_test.cpp)
target_link_libraries(fgmcal_offline_tests PRIVATE fgmcal::offline GTest::gtest_main fgmcal::options)
gtest_discover_tests(fgmcal_offline_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS offline)

add_executable(fgmcal_cdf_tests cdf/cdf_test.cpp)
target_link_libraries(fgmcal_cdf_tests PRIVATE fgmcal::cdf GTest::gtest_main fgmcal::options)
gtest_discover_tests(fgmcal_cdf_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS cdf)

add_executable(fgmcal_io_tests
  io/calibrated_csv_test.cpp
  io/components_toml_test.cpp
  io/csv_samples_test.cpp
  io/recording_test.cpp
  io/spin_harmonic_source_test.cpp
  support/alloc_counter.cpp)
target_link_libraries(fgmcal_io_tests PRIVATE fgmcal::io GTest::gtest_main fgmcal::options)
target_compile_definitions(fgmcal_io_tests PRIVATE FGMCAL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
gtest_discover_tests(fgmcal_io_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS io)

# End-to-end: the real fgmcal binary against an independent Python
# implementation of CALIBRATION.md (Debian's python3-numpy).
add_test(NAME tool.fgmcal_cli COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/tool/test_fgmcal_cli.py
  $<TARGET_FILE:fgmcal> ${PROJECT_SOURCE_DIR})
set_tests_properties(tool.fgmcal_cli PROPERTIES LABELS tool TIMEOUT 300)
# The spedas profile against an independent transcription of the mission's processing.
add_test(NAME tool.mission_profile COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/tool/test_mission_profile.py
  $<TARGET_FILE:fgmcal> ${PROJECT_SOURCE_DIR})
set_tests_properties(tool.mission_profile PROPERTIES LABELS tool TIMEOUT 300)
# Spin fits and DSL/GSE/GSM against an independent transcription of the mission's algorithms.
add_test(NAME tool.products COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/tool/test_products.py
  $<TARGET_FILE:fgmcal> ${PROJECT_SOURCE_DIR})
set_tests_properties(tool.products PROPERTIES LABELS tool TIMEOUT 300)
# Spin-harmonic removal against an independent transcription of the mission's step.
add_test(NAME tool.spin_harmonics COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/tool/test_spin_harmonics.py
  $<TARGET_FILE:fgmcal> ${PROJECT_SOURCE_DIR})
set_tests_properties(tool.spin_harmonics PROPERTIES LABELS tool TIMEOUT 300)
# CDF in (L1) and out (ISTP) against an independent CDF writer/reader, the mission's header rule and JCDF.
add_test(NAME tool.cdf COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/tool/test_cdf.py
  $<TARGET_FILE:fgmcal> ${PROJECT_SOURCE_DIR})
set_tests_properties(tool.cdf PROPERTIES LABELS tool TIMEOUT 300)
add_test(NAME tool.spin_model COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/tool/test_spin_model.py
         $<TARGET_FILE:fgmcal> ${PROJECT_SOURCE_DIR})
set_tests_properties(tool.spin_model PROPERTIES LABELS tool TIMEOUT 300)
add_test(NAME tool.l2 COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/tool/test_l2.py
         $<TARGET_FILE:fgmcal> ${PROJECT_SOURCE_DIR})
set_tests_properties(tool.l2 PROPERTIES LABELS tool TIMEOUT 300)
# A real one-node Slurm started by the test (skipped, with the reason, without slurm-wlm and munge or root).
add_test(NAME tool.slurm COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/tool/test_slurm.py
         $<TARGET_FILE:fgmcal> ${PROJECT_SOURCE_DIR})
set_tests_properties(tool.slurm PROPERTIES LABELS tool TIMEOUT 600)
add_test(NAME tool.spinmodel_ref_selftest COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/tests/support/spinmodel_ref_selftest.py)
set_tests_properties(tool.spinmodel_ref_selftest PROPERTIES LABELS tool TIMEOUT 120)
# Spin-tone removal against an independent transcription of the mission's algorithm.
add_test(NAME tool.spin_tone COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/tool/test_spin_tone.py
  $<TARGET_FILE:fgmcal> ${PROJECT_SOURCE_DIR})
set_tests_properties(tool.spin_tone PROPERTIES LABELS tool TIMEOUT 600)

if(FGMCAL_BUILD_DAEMON)
  add_executable(fgmcal_pipeline_tests
    pipeline/cal_registry_test.cpp
    pipeline/daemon_config_test.cpp
    pipeline/rate_limited_log_test.cpp
    pipeline/spsc_ring_test.cpp
    pipeline/spsc_ring_contract_test.cpp)
  # The pipeline's own headers (the ring, the registry) are visible to its tests only.
  target_include_directories(fgmcal_pipeline_tests PRIVATE ${PROJECT_SOURCE_DIR}/src/pipeline)
  target_link_libraries(fgmcal_pipeline_tests PRIVATE fgmcal::pipeline fgmcal::frames fgmcal::proto GTest::gtest_main
    fgmcal::options)
  target_compile_definitions(fgmcal_pipeline_tests PRIVATE FGMCAL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  gtest_discover_tests(fgmcal_pipeline_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS pipeline)

  add_executable(fgmcal_frames_tests frames/raw_frame_decode_test.cpp frames/accept_frame_test.cpp
    frames/frame_products_test.cpp)
  target_link_libraries(fgmcal_frames_tests PRIVATE fgmcal::frames GTest::gtest_main fgmcal::options)
  gtest_discover_tests(fgmcal_frames_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS frames)

  add_executable(fgmcal_transport_tests transport/transport_test.cpp)
  target_link_libraries(fgmcal_transport_tests PRIVATE fgmcal::transport GTest::gtest_main fgmcal::options)
  gtest_discover_tests(fgmcal_transport_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS transport)

  add_executable(fgmcal_ops_tests ops/liveness_test.cpp)
  target_link_libraries(fgmcal_ops_tests PRIVATE fgmcal::ops GTest::gtest_main fgmcal::options)
  gtest_discover_tests(fgmcal_ops_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS ops)

  add_executable(fgmcal_pipeline_alloc_test pipeline/pipeline_alloc_test.cpp support/alloc_counter.cpp)
  target_link_libraries(fgmcal_pipeline_alloc_test PRIVATE fgmcal::pipeline fgmcal::proto GTest::gtest_main
    fgmcal::options)
  gtest_discover_tests(fgmcal_pipeline_alloc_test DISCOVERY_TIMEOUT 60 PROPERTIES LABELS pipeline)

  # End-to-end through the real daemon, tools and archive (python3-zmq,
  # python3-protobuf): every tests/<dir>/test_*.py is discovered, one CTest
  # entry per unittest case (tests/support/list_py_tests.py), so they run in
  # parallel and fail alone; a new case needs no line here.
  function(fgmcal_discover_py_tests dir)
    file(GLOB scripts CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/test_*.py)
    foreach(script IN LISTS scripts)
      set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${script})
      execute_process(COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/support/list_py_tests.py ${script}
        OUTPUT_VARIABLE cases OUTPUT_STRIP_TRAILING_WHITESPACE RESULT_VARIABLE rc ERROR_VARIABLE err)
      if(NOT rc EQUAL 0)
        message(FATAL_ERROR "discovering ${script}: ${err}")
      endif()
      foreach(t IN LISTS cases)
        add_test(NAME ${dir}.${t} COMMAND /usr/bin/python3 ${script} ${t})
        set_tests_properties(${dir}.${t} PROPERTIES LABELS ${dir} TIMEOUT 300
          ENVIRONMENT "FGMCAL_BUILD=${PROJECT_BINARY_DIR}")
      endforeach()
    endforeach()
  endfunction()
  fgmcal_discover_py_tests(daemon)
  add_test(NAME tool.exit_codes COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/tool/test_exit_codes.py
    ${PROJECT_BINARY_DIR})
  set_tests_properties(tool.exit_codes PROPERTIES LABELS tool TIMEOUT 120)
  # Bounded soak (60 s at 100x nominal): release only, since sanitizer quarantines grow RSS by design.
  add_test(NAME soak.Soak COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/daemon/test_faults.py Soak)
  set_tests_properties(soak.Soak PROPERTIES LABELS soak TIMEOUT 300
    ENVIRONMENT "FGMCAL_BUILD=${PROJECT_BINARY_DIR};FGMCAL_SOAK_SECONDS=60")
endif()

if(FGMCAL_BUILD_DAEMON)
  # fgm-archive: the archive, its HAPI server and the live page.
  pkg_check_modules(TEST_HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
  add_executable(fgmcal_archive_tests archive/hapi_time_test.cpp archive/archive_reader_test.cpp
    archive/http_server_test.cpp archive/http_limits_test.cpp archive/tree_http_test.cpp)
  target_include_directories(fgmcal_archive_tests PRIVATE ${PROJECT_SOURCE_DIR}/src/archive)
  target_link_libraries(fgmcal_archive_tests PRIVATE fgmcal::archive fgmcal::proto PkgConfig::TEST_HTTPLIB
    GTest::gtest_main fgmcal::options)
  gtest_discover_tests(fgmcal_archive_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS archive)
  fgmcal_discover_py_tests(archive)
endif()

if(FGMCAL_BUILD_DAEMON)
  # The Python client package, converter and quicklook against a running fgmcald.
  add_test(NAME clients.python COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/clients/test_client.py)
  set_tests_properties(clients.python PROPERTIES LABELS clients TIMEOUT 300
    ENVIRONMENT "FGMCAL_BUILD=${PROJECT_BINARY_DIR}")
endif()
