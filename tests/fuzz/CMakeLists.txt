# libFuzzer targets (clang). Configure with the `fuzz` preset; run with tools/fuzz.sh.
foreach(t raw_frame cal_file csv)
  add_executable(fuzz_${t} fuzz_${t}.cpp)
  target_compile_options(fuzz_${t} PRIVATE -fsanitize=fuzzer,address,undefined -g)
  target_link_options(fuzz_${t} PRIVATE -fsanitize=fuzzer,address,undefined)
endforeach()
target_link_libraries(fuzz_raw_frame PRIVATE fgmcal::pipeline fgmcal::proto)
target_link_libraries(fuzz_cal_file PRIVATE fgmcal::core)
target_link_libraries(fuzz_csv PRIVATE fgmcal::io)
