add_library(cofsweep_io
  schema.cpp
  config.cpp
  stl.cpp
  measured_csv.cpp
  archive.cpp)
target_include_directories(cofsweep_io PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(cofsweep_io PUBLIC cofsweep_dem tomlplusplus::tomlplusplus ${HDF5_C_LIBRARIES})
target_include_directories(cofsweep_io SYSTEM PUBLIC ${HDF5_C_INCLUDE_DIRS})
target_compile_definitions(cofsweep_io PUBLIC ${HDF5_C_DEFINITIONS} PRIVATE COFSWEEP_VERSION="${PROJECT_VERSION}")
