# transport: ZeroMQ sockets (cppzmq) and CURVE/ZAP; its exceptions stay here.
add_library(fgmcal_transport zmq_transport.cpp curve_auth.cpp)
add_library(fgmcal::transport ALIAS fgmcal_transport)
target_link_libraries(fgmcal_transport PUBLIC fgmcal::core cppzmq PRIVATE tomlplusplus::tomlplusplus fgmcal::options)
fgmcal_layer(fgmcal_transport HEADERS zmq_transport.h curve_auth.h)
