# cdf: NASA's Common Data Format, read (v2.5+, v3, GZIP) and written (v3),
# with CDF_TIME_TT2000 (CDF.md). Knows nothing of THEMIS: the L1 and L2
# layouts are io's.
find_package(ZLIB REQUIRED)
add_library(fgmcal_cdf cdf_reader.cpp cdf_types.cpp cdf_values.cpp cdf_writer.cpp cdf_descriptors.cpp tt2000.cpp)
add_library(fgmcal::cdf ALIAS fgmcal_cdf)
target_include_directories(fgmcal_cdf PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(fgmcal_cdf PUBLIC fgmcal::core PRIVATE ZLIB::ZLIB fgmcal::options)
fgmcal_layer(fgmcal_cdf HEADERS cdf.h cdf_writer.h tt2000.h)
