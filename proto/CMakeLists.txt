# Layer: the wire contract. C++ for the daemon and tools, Python for clients/tests.
find_package(Protobuf REQUIRED)
add_library(fgmcal_proto fgm.proto)
add_library(fgmcal::proto ALIAS fgmcal_proto)
protobuf_generate(TARGET fgmcal_proto LANGUAGE cpp IMPORT_DIRS ${CMAKE_CURRENT_SOURCE_DIR}
                  PROTOC_OUT_DIR ${CMAKE_CURRENT_BINARY_DIR})
target_include_directories(fgmcal_proto PUBLIC ${CMAKE_CURRENT_BINARY_DIR})
target_link_libraries(fgmcal_proto PUBLIC protobuf::libprotobuf)
fgmcal_layer(fgmcal_proto GENERATED fgm.pb.h)

# Python module for tests and clients (python3-protobuf 3.21 matches protoc 3.21).
set(FGMCAL_PY_OUT ${PROJECT_BINARY_DIR}/python)
add_custom_command(OUTPUT ${FGMCAL_PY_OUT}/fgm_pb2.py
  COMMAND ${CMAKE_COMMAND} -E make_directory ${FGMCAL_PY_OUT}
  COMMAND protobuf::protoc --python_out=${FGMCAL_PY_OUT} -I ${CMAKE_CURRENT_SOURCE_DIR}
          ${CMAKE_CURRENT_SOURCE_DIR}/fgm.proto
  DEPENDS fgm.proto)
add_custom_target(fgmcal_proto_py ALL DEPENDS ${FGMCAL_PY_OUT}/fgm_pb2.py)
