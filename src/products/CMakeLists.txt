# products: what users read beyond the calibrated waveform (MISSION_PROCESSING.md
# sections 4 and 5): the spin fits and the coordinate systems DSL, GSE, GSM,
# with the attitude they need. Pure computation; files only for the attitude.
add_library(fgmcal_products attitude.cpp geo_frame.cpp geo_interpolator.cpp spin_fit.cpp spin_model.cpp)
add_library(fgmcal::products ALIAS fgmcal_products)
target_link_libraries(fgmcal_products PUBLIC fgmcal::core PRIVATE fgmcal::options)
fgmcal_layer(fgmcal_products HEADERS coordinates.h spin_fit.h spin_model.h)
