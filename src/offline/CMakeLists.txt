# offline: the pipelines of `fgmcal apply` over whole inputs (CSV, and with
# the daemon's layers recordings), the series they collect for the batch
# steps, and those steps run once for both inputs.
find_package(Threads REQUIRED)
add_library(fgmcal_offline csv_apply.cpp csv_input.cpp dac_stream.cpp spin_tone_plan.cpp collected_series.cpp
  offline_products.cpp apply_report.cpp apply_output.cpp apply_run.cpp spin_model_table.cpp l2_day.cpp l2_tree.cpp)
add_library(fgmcal::offline ALIAS fgmcal_offline)
target_include_directories(fgmcal_offline PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(fgmcal_offline PUBLIC fgmcal::io fgmcal::mission fgmcal::products PRIVATE Threads::Threads fgmcal::options)
set(offline_headers apply_output.h apply_run.h apply_report.h csv_apply.h csv_input.h offline_products.h spin_model_table.h l2_day.h l2_tree.h)
if(FGMCAL_BUILD_DAEMON)
  # Recordings are calibrated by the daemon's own frame code (frames).
  target_sources(fgmcal_offline PRIVATE recording_apply.cpp l1_frames.cpp)
  target_link_libraries(fgmcal_offline PRIVATE fgmcal::frames)
  list(APPEND offline_headers recording_apply.h l1_frames.h)
endif()
fgmcal_layer(fgmcal_offline HEADERS ${offline_headers})
