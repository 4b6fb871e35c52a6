# ops: the metrics and health endpoint (systemd integration lives in the daemon shell).
add_library(fgmcal_ops metrics_server.cpp)
add_library(fgmcal::ops ALIAS fgmcal_ops)
target_link_libraries(fgmcal_ops PUBLIC fgmcal::frames PRIVATE fgmcal::options)
fgmcal_layer(fgmcal_ops HEADERS liveness.h metrics_server.h)
