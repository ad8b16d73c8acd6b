find_package(GTest REQUIRED)
include(GoogleTest)

set(COFSWEEP_TEST_DATA_DIR "${CMAKE_CURRENT_SOURCE_DIR}/data")

# One executable per module keeps failures easy to place; gtest_discover_tests makes
# every TEST a ctest entry, so `ctest -R Hertz` runs just those. The tests of the engine,
# the servo and the shear protocol carry the labels unit-dem and integration-dem (one
# label each: gtest_discover_tests splits a list), so that `ctest -L unit` and
# `ctest -L integration` still select them (-L is a regular expression) and `ctest -L dem`
# selects them all, which scripts/test.sh runs on both code paths of the contact loop
# (docs/validation.md).
# The command line with test hooks switched on from the environment (fault injection,
# synthetic results, a kill inside a commit): tests/support/cofsweep_with_test_hooks.cpp.
add_executable(cofsweep-test-hooks support/cofsweep_with_test_hooks.cpp)
target_include_directories(cofsweep-test-hooks PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(cofsweep-test-hooks PRIVATE cofsweep_cli)

function(cofsweep_test name)
  cmake_parse_arguments(T "" "TIMEOUT" "SOURCES;LIBS;LABELS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE ${T_LIBS} GTest::gtest GTest::gtest_main)
  target_include_directories(${name} PRIVATE ${CMAKE_SOURCE_DIR}/src ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(${name} PRIVATE COFSWEEP_TEST_DATA_DIR="${COFSWEEP_TEST_DATA_DIR}"
                                             COFSWEEP_BINARY="$<TARGET_FILE:cofsweep>"
                                             COFSWEEP_TEST_HOOKS_BINARY="$<TARGET_FILE:cofsweep-test-hooks>")
  if(NOT T_TIMEOUT)
    set(T_TIMEOUT 300)
  endif()
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT ${T_TIMEOUT} LABELS "${T_LABELS}")
endfunction()

cofsweep_test(test_dem
  SOURCES dem/test_contact.cpp dem/test_cohesion.cpp dem/test_mesh.cpp dem/test_motion.cpp dem/test_neighbours.cpp
  LIBS cofsweep_dem LABELS unit-dem)
cofsweep_test(test_servo SOURCES servo/test_pid.cpp servo/test_servo_wall.cpp LIBS cofsweep_servo LABELS unit-dem)
# measured, observe and config link neither HDF5 nor MPI: their tests prove it by linking only them.
cofsweep_test(test_measured SOURCES measured/test_measured_csv.cpp measured/test_rheocompass.cpp
  LIBS cofsweep_measured cofsweep_observe LABELS unit)
cofsweep_test(test_observe
  SOURCES observe/test_yield_locus.cpp
          observe/test_observables.cpp observe/test_calibration_targets.cpp
  LIBS cofsweep_observe LABELS unit)
cofsweep_test(test_config
  SOURCES config/test_stl.cpp config/test_case_config.cpp config/test_sweep_config.cpp
  LIBS cofsweep_config LABELS unit)
target_compile_definitions(test_config PRIVATE COFSWEEP_CONFIG_DIR="${CMAKE_SOURCE_DIR}/configs")
cofsweep_test(test_store SOURCES store/test_archive.cpp store/test_snapshots.cpp LIBS cofsweep_store LABELS unit)
target_compile_definitions(test_store PRIVATE COFSWEEP_CONFIG_DIR="${CMAKE_SOURCE_DIR}/configs")
# The SVG renderer alone (it links nothing else).
cofsweep_test(test_svg_plot SOURCES plot/test_svg_plot.cpp LIBS cofsweep_plot LABELS unit)
# The calibration (src/fit) on synthetic stand-ins of the DEM: cofsweep_fit (and observe, to
# check one definition of the pooled sd), neither the engine nor MPI nor HDF5.
cofsweep_test(test_fit
  SOURCES fit/test_gaussian_process.cpp fit/test_numerics.cpp fit/test_posterior.cpp fit/test_calibration.cpp
          fit/test_comparison.cpp
  LIBS cofsweep_fit cofsweep_observe LABELS unit)
# The fit's domain logic (src/calibrate) with a synthetic model of the features: no DEM.
cofsweep_test(test_calibrate SOURCES calibrate/test_calibrate.cpp LIBS cofsweep_calibrate LABELS unit)
cofsweep_test(test_shear SOURCES shear/test_cell_geometry.cpp shear/test_checkpoint.cpp shear/test_protocol.cpp LIBS cofsweep_shear LABELS integration-dem TIMEOUT 900)
cofsweep_test(test_cli SOURCES app/test_cli.cpp LIBS cofsweep_store LABELS integration TIMEOUT 900)
add_dependencies(test_cli cofsweep)
# The snapshots are read back with VTK and h5py of Debian's own Python (python3-vtk9,
# python3-h5py), not a python3 that happens to come first on PATH.
find_program(COFSWEEP_SYSTEM_PYTHON python3 PATHS /usr/bin NO_DEFAULT_PATH)
if(NOT COFSWEEP_SYSTEM_PYTHON)
  set(COFSWEEP_SYSTEM_PYTHON python3)
endif()
target_compile_definitions(test_cli PRIVATE COFSWEEP_SYSTEM_PYTHON="${COFSWEEP_SYSTEM_PYTHON}"
                                            COFSWEEP_SNAPSHOT_CHECKER="${CMAKE_CURRENT_SOURCE_DIR}/app/check_snapshots.py")
# cofsweep fit under mpirun on the small cell: a known truth recovered, bad input, and the
# ten-draw coverage panel (a few minutes).
cofsweep_test(test_fit_cli SOURCES app/test_fit.cpp LIBS cofsweep_store LABELS integration TIMEOUT 1200)
add_dependencies(test_fit_cli cofsweep)
# cofsweep diagnose under mpirun on the small cell: a hidden cohesion named, none without
# an effect, bad input (about 4 minutes).
cofsweep_test(test_diagnose SOURCES app/test_diagnose.cpp LIBS cofsweep_store LABELS integration TIMEOUT 1200)
add_dependencies(test_diagnose cofsweep)
# cofsweep plot on synthetic archives written directly (no DEM) and measured files: seconds.
cofsweep_test(test_plot SOURCES app/test_plot.cpp LIBS cofsweep_store LABELS integration)
add_dependencies(test_plot cofsweep)
# import and locus end to end: seconds, no DEM.
cofsweep_test(test_cli_observe SOURCES app/test_cli_observe.cpp LABELS integration)
add_dependencies(test_cli_observe cofsweep)

# Against LIGGGHTS 3.8 on the reference cell: ~20 full reference cases, a few minutes.
cofsweep_test(test_validation SOURCES validation/test_liggghts.cpp LIBS cofsweep_store cofsweep_config cofsweep_observe
              LABELS validation TIMEOUT 2400)
target_compile_definitions(test_validation PRIVATE COFSWEEP_CONFIG_DIR="${CMAKE_SOURCE_DIR}/configs")

# mpirun with up to 4 ranks on 2 cores (--oversubscribe); the tests run one at a time
# because each takes the whole machine.
cofsweep_test(test_mpi_sweep SOURCES ensemble/test_mpi_sweep.cpp LIBS cofsweep_store LABELS integration TIMEOUT 900)
add_dependencies(test_mpi_sweep cofsweep cofsweep-test-hooks)
target_compile_definitions(test_mpi_sweep PRIVATE COFSWEEP_SYSTEM_PYTHON="${COFSWEEP_SYSTEM_PYTHON}"
                                                  COFSWEEP_SNAPSHOT_CHECKER="${CMAKE_CURRENT_SOURCE_DIR}/app/check_snapshots.py")

# The bad-input corpus (tests/corpus/MANIFEST).
cofsweep_test(test_corpus SOURCES corpus/test_corpus.cpp LIBS cofsweep_store LABELS integration TIMEOUT 600)
add_dependencies(test_corpus cofsweep)

# cmake --install into a temporary prefix: the files in their places, the completion,
# the man page, the .deb, and the installed binary running the quick default under
# mpirun from an unrelated folder. Runs alone: the quick default takes both cores.
add_test(NAME install_and_run_quick_default COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/app/test_install.sh ${CMAKE_BINARY_DIR})
set_tests_properties(install_and_run_quick_default PROPERTIES TIMEOUT 900 LABELS integration RUN_SERIAL TRUE)

# A real Slurm (slurmctld + slurmd on loopback, munge): the batch scripts of slurm/,
# single node, two nodes, a job array and its merge. Installs slurm-wlm and munge.
add_test(NAME slurm_batch_scripts
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/slurm/run_slurm_tests.sh $<TARGET_FILE:cofsweep> ${CMAKE_SOURCE_DIR})
set_tests_properties(slurm_batch_scripts PROPERTIES TIMEOUT 900 LABELS slurm RUN_SERIAL TRUE)

# Kills at random moments and resume (docs/reliability.md): about 4 minutes.
cofsweep_test(test_kill SOURCES ensemble/test_kill.cpp LIBS cofsweep_store LABELS reliability TIMEOUT 1500)
add_dependencies(test_kill cofsweep cofsweep-test-hooks)

# The dependency rule of docs/architecture.md on every include of src/, and a check that
# the rule can fail (three wrong includes added in memory must each be reported).
add_test(NAME Architecture.EveryIncludeFollowsTheTable
         COMMAND ${COFSWEEP_SYSTEM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/check_dependencies.py ${CMAKE_SOURCE_DIR}/src
                 ${CMAKE_SOURCE_DIR}/docs/architecture.md)
add_test(NAME Architecture.AWrongIncludeIsCaught
         COMMAND ${COFSWEEP_SYSTEM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/check_dependencies.py ${CMAKE_SOURCE_DIR}/src
                 ${CMAKE_SOURCE_DIR}/docs/architecture.md --self-test)
set_tests_properties(Architecture.EveryIncludeFollowsTheTable Architecture.AWrongIncludeIsCaught PROPERTIES LABELS unit)
