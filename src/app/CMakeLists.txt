# The command line as a library (run_cli), linked by the cofsweep binary and by the
# test build with hooks (tests/support/).
add_library(cofsweep_cli cli.cpp cmd_run.cpp cmd_case.cpp cmd_params.cpp cmd_summary.cpp cmd_export_mesh.cpp
  cmd_merge.cpp cmd_plot.cpp cmd_inspect.cpp cmd_import.cpp cmd_locus.cpp cmd_fit.cpp cmd_diagnose.cpp cmd_export_measured.cpp report.cpp
  summary_table.cpp)
target_include_directories(cofsweep_cli PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(cofsweep_cli PUBLIC cofsweep_calibrate cofsweep_ensemble cofsweep_store cofsweep_config cofsweep_observe cofsweep_fit
                                          cofsweep_plot cofsweep_shear CLI11::CLI11)
target_compile_definitions(cofsweep_cli PRIVATE COFSWEEP_VERSION="${PROJECT_VERSION}")

add_executable(cofsweep main.cpp)
target_link_libraries(cofsweep PRIVATE cofsweep_cli)
install(TARGETS cofsweep)

# The man page and the bash completion, made from the program's own --help texts
# (scripts/make-manpage.sh, scripts/make-completion.sh), so that they cannot disagree.
set(share ${CMAKE_BINARY_DIR}/share)
add_custom_command(
  OUTPUT ${share}/man/man1/cofsweep.1
  COMMAND ${CMAKE_COMMAND} -E make_directory ${share}/man/man1
  COMMAND bash ${CMAKE_SOURCE_DIR}/scripts/make-manpage.sh $<TARGET_FILE:cofsweep> ${share}/man/man1/cofsweep.1
  DEPENDS cofsweep ${CMAKE_SOURCE_DIR}/scripts/make-manpage.sh
  COMMENT "Man page cofsweep.1 from cofsweep --help"
  VERBATIM)
add_custom_command(
  OUTPUT ${share}/bash-completion/completions/cofsweep
  COMMAND ${CMAKE_COMMAND} -E make_directory ${share}/bash-completion/completions
  COMMAND bash ${CMAKE_SOURCE_DIR}/scripts/make-completion.sh $<TARGET_FILE:cofsweep>
          ${share}/bash-completion/completions/cofsweep
  DEPENDS cofsweep ${CMAKE_SOURCE_DIR}/scripts/make-completion.sh
  COMMENT "Bash completion of cofsweep from cofsweep --help"
  VERBATIM)
add_custom_target(cofsweep_manpage_completion ALL
                  DEPENDS ${share}/man/man1/cofsweep.1 ${share}/bash-completion/completions/cofsweep)
install(FILES ${share}/man/man1/cofsweep.1 DESTINATION ${CMAKE_INSTALL_MANDIR}/man1)
install(FILES ${share}/bash-completion/completions/cofsweep DESTINATION ${CMAKE_INSTALL_DATADIR}/bash-completion/completions)
