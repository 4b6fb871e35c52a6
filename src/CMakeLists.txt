# Layer 1: the calibration core. Eigen only: no ZeroMQ, protobuf or spdlog.
add_library(fgmcal_core
  core/cal_builder.cpp
  core/cal_file.cpp
  core/cal_math.cpp
  core/calibrator.cpp
  core/dac_correction.cpp
  core/spin_tone.cpp
  core/sim_chain.cpp
  core/fgm_header.cpp
  core/iso_time.cpp
  core/kernel.cpp)
add_library(fgmcal::core ALIAS fgmcal_core)
target_include_directories(fgmcal_core PUBLIC ${PROJECT_SOURCE_DIR}/include
  PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated ${CMAKE_CURRENT_SOURCE_DIR}/core)
# The shipped DAC table is the built-in default: one source for both.
set(FGMCAL_DAC_TABLE_FILE ${PROJECT_SOURCE_DIR}/deploy/dac/thm_fgm_dac_corrections.txt)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${FGMCAL_DAC_TABLE_FILE})
file(READ ${FGMCAL_DAC_TABLE_FILE} FGMCAL_DAC_TABLE_TEXT)
configure_file(core/dac_table_builtin.h.in ${CMAKE_CURRENT_BINARY_DIR}/generated/dac_table_builtin.h @ONLY)
find_package(Threads REQUIRED)
target_link_libraries(fgmcal_core PUBLIC Eigen3::Eigen PRIVATE Threads::Threads fgmcal::options)

# Layer 2: file formats and offline pipelines (CSV, component TOML).
add_library(fgmcal_io
  io/components_toml.cpp
  io/csv_apply.cpp
  io/csv_samples.cpp
  io/recording.cpp)
add_library(fgmcal::io ALIAS fgmcal_io)
target_link_libraries(fgmcal_io PUBLIC fgmcal::core PRIVATE tomlplusplus::tomlplusplus fgmcal::options)



if(FGMCAL_BUILD_DAEMON)
  # Layer 3: ZeroMQ transport (cppzmq).
  add_library(fgmcal_transport transport/zmq_transport.cpp transport/curve_auth.cpp)
  add_library(fgmcal::transport ALIAS fgmcal_transport)
  target_link_libraries(fgmcal_transport PUBLIC fgmcal::core fgmcal::frames cppzmq
    PRIVATE tomlplusplus::tomlplusplus fgmcal::options)

  # Frames: RawFrame validation and RawFrame -> SslFrame, shared by the daemon
  # and the offline tool (so live and offline are the same code).
  add_library(fgmcal_frames
    frames/daemon_counters.cpp
    frames/frame_calibrator.cpp
    frames/raw_frame_check.cpp)
  add_library(fgmcal::frames ALIAS fgmcal_frames)
  target_link_libraries(fgmcal_frames PUBLIC fgmcal::core fgmcal::proto PRIVATE fgmcal::options)

  # Layer 4: the daemon pipeline (threads, ring, hot reload, counters, config).
  add_library(fgmcal_pipeline
    pipeline/cal_registry.cpp
    pipeline/daemon_config.cpp
    pipeline/pipeline.cpp
    pipeline/receiver.cpp
    pipeline/worker.cpp)
  add_library(fgmcal::pipeline ALIAS fgmcal_pipeline)
  target_include_directories(fgmcal_pipeline PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/pipeline)
  target_link_libraries(fgmcal_pipeline
    PUBLIC fgmcal::core fgmcal::transport fgmcal::proto fgmcal::frames
    PRIVATE tomlplusplus::tomlplusplus spdlog::spdlog fmt::fmt fgmcal::options)

  # Layer 5b: the archive (SQLite) and its HAPI server and live page, for
  # fgm-archive: a downstream subscriber of fgmcald.
  find_package(SQLite3 REQUIRED)
  pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
  set(FGMCAL_QUICKLOOK_FILE ${CMAKE_CURRENT_SOURCE_DIR}/archive/web/quicklook.html)
  set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${FGMCAL_QUICKLOOK_FILE})
  file(READ ${FGMCAL_QUICKLOOK_FILE} FGMCAL_QUICKLOOK_HTML)
  configure_file(archive/web/quicklook_page.h.in ${CMAKE_CURRENT_BINARY_DIR}/generated/quicklook_page.h @ONLY)
  add_library(fgmcal_archive archive/archive.cpp archive/hapi_time.cpp archive/hapi_server.cpp)
  add_library(fgmcal::archive ALIAS fgmcal_archive)
  target_include_directories(fgmcal_archive PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated)
  target_link_libraries(fgmcal_archive PUBLIC fgmcal::core SQLite::SQLite3
    PRIVATE fgmcal::proto PkgConfig::HTTPLIB fgmcal::options)

  # Layer 5: operations (metrics over HTTP; systemd integration lives in the daemon shell).
  add_library(fgmcal_ops ops/metrics_server.cpp)
  add_library(fgmcal::ops ALIAS fgmcal_ops)
  target_link_libraries(fgmcal_ops PUBLIC fgmcal::frames PRIVATE fgmcal::options)
endif()

# The offline tool: CSV and (with the daemon layers) recordings.
add_executable(fgmcal tool/fgmcal_main.cpp)
target_link_libraries(fgmcal PRIVATE fgmcal::io CLI11::CLI11 fgmcal::options)
if(FGMCAL_BUILD_DAEMON)
  target_sources(fgmcal PRIVATE tool/recording_apply.cpp)
  target_link_libraries(fgmcal PRIVATE fgmcal::frames)
  target_compile_definitions(fgmcal PRIVATE FGMCAL_WITH_RECORDINGS=1)
endif()
install(TARGETS fgmcal RUNTIME DESTINATION bin)
