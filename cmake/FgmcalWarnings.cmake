# fgmcal_options: warnings, determinism and sanitizer flags shared by every target.
add_library(fgmcal_options INTERFACE)
add_library(fgmcal::options ALIAS fgmcal_options)
target_compile_options(fgmcal_options INTERFACE
  -Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor -Wold-style-cast -Wcast-align
  -Wunused -Woverloaded-virtual -Wdouble-promotion -Wformat=2
  # No FMA contraction: the SIMD clones, the scalar oracle and every build give
  # bit-identical results, so live and replayed calibrations can be compared exactly.
  -ffp-contract=off)
if(FGMCAL_WERROR)
  target_compile_options(fgmcal_options INTERFACE -Werror)
endif()
if(FGMCAL_SANITIZE)
  target_compile_options(fgmcal_options INTERFACE -fsanitize=${FGMCAL_SANITIZE} -fno-omit-frame-pointer -g1)
  target_link_options(fgmcal_options INTERFACE -fsanitize=${FGMCAL_SANITIZE})
  if(FGMCAL_SANITIZE MATCHES "thread")
    # The target_clones ifunc resolver runs before the TSan runtime is up and crashes.
    target_compile_definitions(fgmcal_options INTERFACE FGMCAL_NO_CLONES)
  endif()
  if(FGMCAL_SANITIZE MATCHES "undefined")
    target_compile_options(fgmcal_options INTERFACE -fno-sanitize-recover=undefined)
  endif()
endif()
target_compile_definitions(fgmcal_options INTERFACE FGMCAL_VERSION="${PROJECT_VERSION}")
# Contracts (FGMCAL_DCHECK, include/fgmcal/check.h) are checked in Debug and in
# every sanitizer build, whatever its build type; release builds compile them out.
target_compile_definitions(fgmcal_options INTERFACE $<$<CONFIG:Debug>:FGMCAL_DCHECKS=1>)
if(FGMCAL_SANITIZE)
  target_compile_definitions(fgmcal_options INTERFACE FGMCAL_DCHECKS=1)
endif()

# fgmcal_main_sources(files...): a program's main parses its flags with CLI11
# (header-only in Debian's 2.1.2: each main compiles its own copy) and then
# calls a library. Under a sanitizer, CLI11's code is most of such a file's
# compile time (fgm_proxy.cpp under ASan: 14.5 s at -O1, 8.3 s at -O0) and
# runs once per process, so those files are built at -O0 there; the libraries
# and tests keep the preset's level. Release builds are untouched.
function(fgmcal_main_sources)
  if(FGMCAL_SANITIZE)
    set_source_files_properties(${ARGN} DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR} PROPERTIES COMPILE_OPTIONS -O0)
  endif()
endfunction()
