add_executable(fgmcald fgmcald_main.cpp)
target_link_libraries(fgmcald PRIVATE fgmcal::pipeline CLI11::CLI11 spdlog::spdlog fmt::fmt fgmcal::options)
install(TARGETS fgmcald RUNTIME DESTINATION bin)
