find_package(benchmark REQUIRED)
add_executable(fgmcal_kernel_bench kernel_bench.cpp)
target_link_libraries(fgmcal_kernel_bench PRIVATE fgmcal::core benchmark::benchmark fgmcal::options)
