# frames: RawFrame acceptance and RawFrame -> SslFrame, shared by the daemon
# and the offline tool (so live and offline are the same code), and the
# daemon's counter table.
add_library(fgmcal_frames
  daemon_counters.cpp
  frame_calibrator.cpp
  frame_products.cpp
  raw_frame_check.cpp
  reject.cpp)
add_library(fgmcal::frames ALIAS fgmcal_frames)
target_link_libraries(fgmcal_frames PUBLIC fgmcal::mission fgmcal::products fgmcal::proto PRIVATE fgmcal::options)
fgmcal_layer(fgmcal_frames HEADERS daemon_counters.h frame_calibrator.h frame_products.h raw_frame_check.h reject.h sequence_tracker.h)
