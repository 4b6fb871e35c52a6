# archive: the calibrated archive (SQLite), its HAPI server and the live page,
# and its daily L2 files (io's L2 layout), for fgm-archive, a downstream
# subscriber of fgmcald.
find_package(SQLite3 REQUIRED)
find_package(ZLIB REQUIRED)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
set(FGMCAL_QUICKLOOK_FILE ${CMAKE_CURRENT_SOURCE_DIR}/web/quicklook.html)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${FGMCAL_QUICKLOOK_FILE})
file(READ ${FGMCAL_QUICKLOOK_FILE} FGMCAL_QUICKLOOK_HTML)
configure_file(web/quicklook_page.h.in ${CMAKE_CURRENT_BINARY_DIR}/generated/quicklook_page.h @ONLY)
add_library(fgmcal_archive archive_writer.cpp archive_reader.cpp hapi_time.cpp hapi_protocol.cpp hapi_metadata.cpp hapi_request.cpp hapi_data.cpp hapi_binary.cpp hapi_text.cpp hapi_server.cpp archive_ingest.cpp http_server.cpp http_response.cpp http_parse.cpp http_write.cpp http_listen.cpp
  archive_l2_day.cpp live_l2.cpp tree_files.cpp tree_http.cpp)
add_library(fgmcal::archive ALIAS fgmcal_archive)
# The sample times' rounding (hapi_time.cpp) is vectorised only where GCC may
# assume comparisons do not trap (its if-conversion); nothing here uses
# floating-point exceptions, and every value is the same.
set_source_files_properties(hapi_time.cpp PROPERTIES COMPILE_OPTIONS -fno-trapping-math)
target_include_directories(fgmcal_archive PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(fgmcal_archive PUBLIC fgmcal::core fgmcal::transport
  PRIVATE fgmcal::proto fgmcal::io SQLite::SQLite3 PkgConfig::HTTPLIB ZLIB::ZLIB fgmcal::options)
fgmcal_layer(fgmcal_archive HEADERS archive.h hapi.h archive_ingest.h live_l2.h)
