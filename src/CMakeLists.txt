# One target per folder, dependencies pointing down only (CONTRIBUTING.md,
# "Layers"); fgmcal_layer() declares each target's public headers and
# cmake/check_layers.py fails the build when an #include crosses a layer the
# target does not link.
add_subdirectory(core)
add_subdirectory(cdf)
add_subdirectory(mission)
add_subdirectory(products)
add_subdirectory(io)
if(FGMCAL_BUILD_DAEMON)
  add_subdirectory(frames)
  add_subdirectory(transport)
  add_subdirectory(pipeline)
  add_subdirectory(ops)
  add_subdirectory(archive)
endif()
add_subdirectory(offline)
