add_library(cofsweep_dem
  dem/particles.cpp
  dem/mesh.cpp
  dem/neighbour_list.cpp
  dem/world.cpp
  dem/shear_cell.cpp
  dem/packing.cpp)
target_include_directories(cofsweep_dem PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})

add_library(cofsweep_servo servo/pid.cpp servo/servo_wall.cpp)
target_link_libraries(cofsweep_servo PUBLIC cofsweep_dem)

add_library(cofsweep_shear dem/shear_test.cpp)
target_link_libraries(cofsweep_shear PUBLIC cofsweep_dem cofsweep_servo)

add_subdirectory(io)

add_library(cofsweep_ensemble ensemble/case_execution.cpp ensemble/runner.cpp)
target_link_libraries(cofsweep_ensemble PUBLIC cofsweep_io cofsweep_shear Boost::mpi Boost::serialization MPI::MPI_CXX)
add_subdirectory(app)
