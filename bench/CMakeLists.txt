# bench_fit: the calibration on its synthetic stand-ins (docs/fit.md). It needs neither
# Google Benchmark nor the engine, and shares the tests' stand-ins, so it is built with the
# tests as well.
add_executable(bench_fit bench_fit.cpp)
target_link_libraries(bench_fit PRIVATE cofsweep_fit)
target_include_directories(bench_fit PRIVATE ${CMAKE_SOURCE_DIR}/tests)
if(NOT COFSWEEP_BUILD_BENCHMARKS)
  return()
endif()

add_executable(bench_shear_kernel bench_shear_kernel.cpp)
target_link_libraries(bench_shear_kernel PRIVATE cofsweep_config cofsweep_shear)

find_package(benchmark REQUIRED)
add_executable(bench_micro bench_micro.cpp)
target_link_libraries(bench_micro PRIVATE cofsweep_dem cofsweep_shear benchmark::benchmark)

add_executable(bench_master bench_master.cpp)
target_link_libraries(bench_master PRIVATE cofsweep_ensemble cofsweep_store)
target_include_directories(bench_master PRIVATE ${CMAKE_SOURCE_DIR}/tests)
