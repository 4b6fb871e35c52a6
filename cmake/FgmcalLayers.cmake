# The layer rule, declared once and enforced by the build.
#
# Each target under src/, daemon/ and tools/ calls fgmcal_layer() with the
# headers it owns in include/fgmcal/ (its public contract; its other headers
# stay beside its sources). Its dependencies are what target_link_libraries
# already says. fgmcal_check_layers(), called last by the top-level
# CMakeLists, writes both down and adds the `fgmcal_layer_check` step to ALL:
# cmake/check_layers.py fails the build when a file of a target includes a
# header owned by a target it does not link (for a public header: does not
# link PUBLIC), or a third-party header (<zmq.hpp>, <sqlite3.h>, ...) of a
# package it does not link (PUBLIC), when a header in include/fgmcal/ has no
# owner or two, or when one is used by no target but its owner (then it
# belongs beside the sources).

# fgmcal_layer(TARGET [HEADERS h...] [GENERATED h...])
function(fgmcal_layer target)
  cmake_parse_arguments(L "" "" "HEADERS;GENERATED" ${ARGN})
  set_property(GLOBAL APPEND PROPERTY FGMCAL_LAYER_TARGETS ${target})
  set_property(TARGET ${target} PROPERTY FGMCAL_PUBLIC_HEADERS "${L_HEADERS}")
  set_property(TARGET ${target} PROPERTY FGMCAL_GENERATED_HEADERS "${L_GENERATED}")
endfunction()

# What `target` links (prop LINK_LIBRARIES) or links PUBLIC (INTERFACE_LINK_LIBRARIES):
# our targets by their real names, third-party packages as target_link_libraries
# names them (SQLite::SQLite3, cppzmq): check_layers.py maps those to the headers
# they allow. A package's imported target is visible only in the folder that found
# it, so it is recorded by name, not looked up.
function(_fgmcal_layer_deps out target prop)
  get_target_property(libs ${target} ${prop})
  set(deps "")
  if(libs)
    foreach(l IN LISTS libs)
      if(l MATCHES "^\\$<" OR l MATCHES "^-")
        continue()  # $<LINK_ONLY:...> (a private dependency) or a linker flag
      endif()
      if(TARGET ${l})
        get_target_property(real ${l} ALIASED_TARGET)
        if(real)
          set(l ${real})
        endif()
      endif()
      list(APPEND deps ${l})
    endforeach()
  endif()
  set(${out} "${deps}" PARENT_SCOPE)
endfunction()

function(fgmcal_check_layers)
  get_property(targets GLOBAL PROPERTY FGMCAL_LAYER_TARGETS)
  set(spec "include ${PROJECT_SOURCE_DIR}/include/fgmcal\n")
  set(inputs "")
  foreach(t IN LISTS targets)
    get_target_property(dir ${t} SOURCE_DIR)
    get_target_property(srcs ${t} SOURCES)
    get_target_property(hdrs ${t} FGMCAL_PUBLIC_HEADERS)
    get_target_property(gens ${t} FGMCAL_GENERATED_HEADERS)
    _fgmcal_layer_deps(links ${t} LINK_LIBRARIES)
    _fgmcal_layer_deps(iface ${t} INTERFACE_LINK_LIBRARIES)
    string(APPEND spec "target ${t}\ndir ${dir}\n")
    foreach(s IN LISTS srcs)
      if(NOT IS_ABSOLUTE ${s})
        set(s ${dir}/${s})
      endif()
      # Generated sources (protoc's, in the build tree) are not ours to check, and
      # naming them as inputs would need their generator's rule in this directory,
      # which only Ninja resolves across directories (Makefiles: "No rule to make target").
      if(s MATCHES "\\.(cpp|h)$" AND NOT s MATCHES "^${PROJECT_BINARY_DIR}/")
        string(APPEND spec "source ${s}\n")
        list(APPEND inputs ${s})
      endif()
    endforeach()
    foreach(h IN LISTS hdrs)
      string(APPEND spec "header ${h}\n")
      list(APPEND inputs ${PROJECT_SOURCE_DIR}/include/fgmcal/${h})
    endforeach()
    foreach(h IN LISTS gens)
      string(APPEND spec "generated ${h}\n")
    endforeach()
    foreach(l IN LISTS links)
      string(APPEND spec "links ${l}\n")
    endforeach()
    foreach(l IN LISTS iface)
      string(APPEND spec "public ${l}\n")
    endforeach()
  endforeach()
  set(spec_file ${PROJECT_BINARY_DIR}/fgmcal_layers.txt)
  file(WRITE ${spec_file}.new "${spec}")
  file(COPY_FILE ${spec_file}.new ${spec_file} ONLY_IF_DIFFERENT)
  file(GLOB_RECURSE all_headers CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/include/fgmcal/*.h
       ${PROJECT_SOURCE_DIR}/src/*.h ${PROJECT_SOURCE_DIR}/daemon/*.h ${PROJECT_SOURCE_DIR}/tools/*.h)
  set(stamp ${PROJECT_BINARY_DIR}/fgmcal_layers.ok)
  add_custom_command(OUTPUT ${stamp}
    COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/cmake/check_layers.py ${spec_file}
    COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/cmake/check_sizes.py ${PROJECT_SOURCE_DIR}
    COMMAND ${CMAKE_COMMAND} -E touch ${stamp}
    DEPENDS ${PROJECT_SOURCE_DIR}/cmake/check_layers.py ${PROJECT_SOURCE_DIR}/cmake/check_sizes.py ${spec_file}
            ${inputs} ${all_headers}
    COMMENT "Checking the layer and size rules (CONTRIBUTING.md)" VERBATIM)
  add_custom_target(fgmcal_layer_check ALL DEPENDS ${stamp})
endfunction()
