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
