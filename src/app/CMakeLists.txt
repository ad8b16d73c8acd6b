# The command line as a library (run_cli), linked by the cofsweep binary and by the
# test build with hooks (tests/support/).
add_library(cofsweep_cli cli.cpp cmd_run.cpp cmd_case.cpp cmd_params.cpp cmd_summary.cpp cmd_export_mesh.cpp
  cmd_merge.cpp cmd_plot.cpp cmd_inspect.cpp cmd_import.cpp cmd_locus.cpp report.cpp summary_table.cpp)
target_include_directories(cofsweep_cli PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(cofsweep_cli PUBLIC cofsweep_ensemble cofsweep_store cofsweep_config cofsweep_observe
                                          cofsweep_plot cofsweep_shear CLI11::CLI11)
target_compile_definitions(cofsweep_cli PRIVATE COFSWEEP_VERSION="${PROJECT_VERSION}")

add_executable(cofsweep main.cpp)
target_link_libraries(cofsweep PRIVATE cofsweep_cli)
install(TARGETS cofsweep)
