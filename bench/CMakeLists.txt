find_package(benchmark REQUIRED)
add_executable(fgmcal_kernel_bench kernel_bench.cpp)
target_link_libraries(fgmcal_kernel_bench PRIVATE fgmcal::mission benchmark::benchmark fgmcal::options)
target_include_directories(fgmcal_kernel_bench PRIVATE ${PROJECT_SOURCE_DIR}/src/core)  # the core-private kernel.h
add_executable(fgmcal_cdf_bench cdf_bench.cpp)
target_link_libraries(fgmcal_cdf_bench PRIVATE fgmcal::cdf benchmark::benchmark fgmcal::options)
if(FGMCAL_BUILD_DAEMON)
  # The products' computation per sample (issue 37): despin, GSE/GSM, spin fits.
  add_executable(fgmcal_products_bench products_bench.cpp)
  target_link_libraries(fgmcal_products_bench PRIVATE fgmcal::frames benchmark::benchmark fgmcal::options)
  add_executable(fgm-bench fgm_bench.cpp)
  target_link_libraries(fgm-bench PRIVATE fgmcal::core fgmcal::proto cppzmq CLI11::CLI11 fgmcal::options)
  # The fair baseline of issue 10: SUB -> PUB of messages of the calibrated size, nothing else.
  add_executable(bare-forwarder bare_forwarder.cpp)
  target_link_libraries(bare-forwarder PRIVATE fgmcal::core fgmcal::proto cppzmq CLI11::CLI11 fgmcal::options)
endif()
# The I/O floor of fgmcal apply CSV -> CSV (issue 26): parse and format only.
find_package(Threads REQUIRED)
add_executable(csv_floor csv_floor.cpp)
target_link_libraries(csv_floor PRIVATE fgmcal::core Threads::Threads fgmcal::options)
