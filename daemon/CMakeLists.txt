add_executable(fgmcald fgmcald_main.cpp)
fgmcal_main_sources(fgmcald_main.cpp)
target_link_libraries(fgmcald PRIVATE fgmcal::pipeline fgmcal::ops PkgConfig::SYSTEMD CLI11::CLI11 spdlog::spdlog
  fmt::fmt fgmcal::options)
fgmcal_layer(fgmcald)
install(TARGETS fgmcald RUNTIME DESTINATION bin)
