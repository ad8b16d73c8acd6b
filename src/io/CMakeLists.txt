# The built-in default sweep is configs/quick-default.toml, compiled in.
set(quick_default ${CMAKE_SOURCE_DIR}/configs/quick-default.toml)
file(READ ${quick_default} COFSWEEP_QUICK_DEFAULT_TOML)
configure_file(quick_default_sweep.h.in ${CMAKE_CURRENT_BINARY_DIR}/quick_default_sweep.h @ONLY)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${quick_default})

add_library(cofsweep_io
  schema.cpp
  config.cpp
  sweep_config.cpp
  stl.cpp
  measured_csv.cpp
  archive.cpp
  tracked_file.cpp
  sweep_archive.cpp
  svg_plot.cpp)
target_include_directories(cofsweep_io PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/.. PRIVATE ${CMAKE_CURRENT_BINARY_DIR})
target_link_libraries(cofsweep_io PUBLIC cofsweep_shear tomlplusplus::tomlplusplus Boost::serialization ${HDF5_C_LIBRARIES} ZLIB::ZLIB)
target_include_directories(cofsweep_io SYSTEM PUBLIC ${HDF5_C_INCLUDE_DIRS})
target_compile_definitions(cofsweep_io PUBLIC ${HDF5_C_DEFINITIONS} PRIVATE COFSWEEP_VERSION="${PROJECT_VERSION}")
