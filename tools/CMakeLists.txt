# Every program's main is here, one file named after the program
# (fgm-sim -> fgm_sim.cpp), except the daemon's (daemon/). A main parses its
# flags and calls a library target under src/ for everything else.
#
# The offline tool `fgmcal`: CSV and (with the daemon layers) recordings.
add_executable(fgmcal fgmcal.cpp fgmcal_l2.cpp)
fgmcal_main_sources(fgmcal.cpp fgmcal_l2.cpp)
# Where the tests, benches and demo have always found it.
set_target_properties(fgmcal PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/src)
target_link_libraries(fgmcal PRIVATE fgmcal::offline CLI11::CLI11 fgmcal::options)
if(FGMCAL_BUILD_DAEMON)
  target_link_libraries(fgmcal PRIVATE fgmcal::frames)
  target_compile_definitions(fgmcal PRIVATE FGMCAL_WITH_RECORDINGS=1)
endif()
fgmcal_layer(fgmcal)
install(TARGETS fgmcal RUNTIME DESTINATION bin)
if(NOT FGMCAL_BUILD_DAEMON)
  return()
endif()

add_executable(fgm-sim fgm_sim.cpp)
target_link_libraries(fgm-sim PRIVATE fgmcal::core fgmcal::transport fgmcal::proto CLI11::CLI11 fgmcal::options)
add_executable(fgm-sub fgm_sub.cpp)
target_link_libraries(fgm-sub PRIVATE fgmcal::io fgmcal::transport fgmcal::proto CLI11::CLI11 fgmcal::options)
install(TARGETS fgm-sim fgm-sub RUNTIME DESTINATION bin)
add_executable(fgm-record fgm_record.cpp)
target_link_libraries(fgm-record PRIVATE fgmcal::io fgmcal::transport CLI11::CLI11 fgmcal::options)
add_executable(fgm-replay fgm_replay.cpp)
target_link_libraries(fgm-replay PRIVATE fgmcal::io fgmcal::offline fgmcal::transport fgmcal::proto CLI11::CLI11 fgmcal::options)
install(TARGETS fgm-record fgm-replay RUNTIME DESTINATION bin)
add_executable(fgm-proxy fgm_proxy.cpp)
target_link_libraries(fgm-proxy PRIVATE fgmcal::core cppzmq CLI11::CLI11 fgmcal::options)
install(TARGETS fgm-proxy RUNTIME DESTINATION bin)
add_executable(fgm-archive fgm_archive.cpp)
target_link_libraries(fgm-archive PRIVATE fgmcal::archive fgmcal::io fgmcal::transport fgmcal::proto CLI11::CLI11
  fgmcal::options)
install(TARGETS fgm-archive RUNTIME DESTINATION bin)
foreach(t fgm-sim fgm-sub fgm-record fgm-replay fgm-proxy fgm-archive)
  fgmcal_layer(${t})
endforeach()
fgmcal_main_sources(fgm_sim.cpp fgm_sub.cpp fgm_record.cpp fgm_replay.cpp fgm_proxy.cpp fgm_archive.cpp)
