# core: the document's calibration (THM_SOC_113): cal files, cal-file
# creation from the document's tables, Mfilter, the SIMD kernel, the packet
# header, times; the base utilities every layer shares (Status, checks, line
# fields, the helper and writer threads, the reload watcher). Eigen only: no ZeroMQ, protobuf, spdlog or files beyond the
# cal file. The mission's processing beyond the document is in src/mission.
add_library(fgmcal_core
  cal_builder.cpp
  async_writer.cpp
  cal_file.cpp
  shortest_double.cpp
  reload_watcher.cpp
  thread_pool.cpp part_file.cpp
  cal_math.cpp
  calibrator.cpp
  sim_chain.cpp
  fgm_header.cpp
  iso_time.cpp
  kernel.cpp)
add_library(fgmcal::core ALIAS fgmcal_core)
target_include_directories(fgmcal_core PUBLIC ${PROJECT_SOURCE_DIR}/include PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
find_package(Threads REQUIRED)
target_link_libraries(fgmcal_core PUBLIC Eigen3::Eigen Threads::Threads PRIVATE fgmcal::options)
fgmcal_layer(fgmcal_core HEADERS
  async_writer.h cal_builder.h cal_file.h cal_math.h calibrator.h check.h exit_codes.h fgm_header.h thread_pool.h part_file.h
  registry.h reload_watcher.h
  line_fields.h
  shortest_double.h
  sample_views.h
  host_port.h interpol.h iso_time.h names.h phase_reference.h probe.h sim_chain.h status.h version.h)
