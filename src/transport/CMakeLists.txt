# transport: ZeroMQ sockets (cppzmq) and CURVE/ZAP; its exceptions stay here.
find_package(Threads REQUIRED)
add_library(fgmcal_transport zmq_transport.cpp curve_auth.cpp curve_client.cpp message_feed.cpp)
add_library(fgmcal::transport ALIAS fgmcal_transport)
target_link_libraries(fgmcal_transport PUBLIC fgmcal::core cppzmq PRIVATE Threads::Threads tomlplusplus::tomlplusplus fgmcal::options)
fgmcal_layer(fgmcal_transport HEADERS zmq_transport.h curve_auth.h curve_client.h message_feed.h)
