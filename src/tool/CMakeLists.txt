# The offline tool `fgmcal`: CSV and (with the daemon layers) recordings.
add_executable(fgmcal fgmcal_main.cpp)
# Where the tests, benches and demo have always found it.
set_target_properties(fgmcal PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/src)
target_link_libraries(fgmcal PRIVATE fgmcal::io CLI11::CLI11 fgmcal::options)
if(FGMCAL_BUILD_DAEMON)
  target_sources(fgmcal PRIVATE recording_apply.cpp)
  target_link_libraries(fgmcal PRIVATE fgmcal::frames)
  target_compile_definitions(fgmcal PRIVATE FGMCAL_WITH_RECORDINGS=1)
endif()
fgmcal_layer(fgmcal)
install(TARGETS fgmcal RUNTIME DESTINATION bin)
