# pipeline: the daemon's threads (receiver, worker), the ring, hot reload, config.
add_library(fgmcal_pipeline
  cal_registry.cpp
  daemon_config.cpp
  daemon_flags.cpp
  pipeline.cpp
  receiver.cpp
  worker.cpp
  worker_products.cpp)
add_library(fgmcal::pipeline ALIAS fgmcal_pipeline)
target_include_directories(fgmcal_pipeline PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(fgmcal_pipeline
  PUBLIC fgmcal::core fgmcal::transport fgmcal::proto fgmcal::frames
  PRIVATE fgmcal::io tomlplusplus::tomlplusplus spdlog::spdlog fmt::fmt fgmcal::options)
fgmcal_layer(fgmcal_pipeline HEADERS pipeline.h daemon_config.h)
