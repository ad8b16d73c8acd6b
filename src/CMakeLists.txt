# One library per folder, in dependency order: each links only what its concern needs
# (docs/architecture.md). Nothing below `store` knows HDF5; nothing below `ensemble`
# knows MPI; `config` and `observe` build without either.

# common: the input-error type every reader throws, and writing a text file atomically.
add_library(cofsweep_common common/text_file.cpp)
target_include_directories(cofsweep_common PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})

# dem: the engine (particles, contact sub-models, neighbour search, mesh walls, integrator).
add_library(cofsweep_dem
  dem/particles.cpp
  dem/mesh.cpp
  dem/neighbour_list.cpp
  dem/world.cpp
  dem/packing.cpp
  dem/contact/registry.cpp)
target_include_directories(cofsweep_dem PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})

# servo: PID with anti-windup and output limitation, bound to a mesh of the engine.
add_library(cofsweep_servo servo/pid.cpp servo/servo_wall.cpp)
target_link_libraries(cofsweep_servo PUBLIC cofsweep_dem)

# The I/O libraries live under io/ (io/config, io/store, io/measured); their headers are
# included as "config/...", "store/..." and "measured/...".
set(COFSWEEP_IO_INCLUDE ${CMAKE_CURRENT_SOURCE_DIR}/io)

# measured: the measured-data model, the cofsweep-measured CSV and the RheoCompass reader
# (no engine, no HDF5, no MPI).
add_library(cofsweep_measured io/measured/stress_point.cpp io/measured/measured_csv.cpp io/measured/rheocompass.cpp)
target_include_directories(cofsweep_measured PUBLIC ${COFSWEEP_IO_INCLUDE})
target_link_libraries(cofsweep_measured PUBLIC cofsweep_common)

# observe: every observable derived from measured or simulated stresses (no engine, no
# HDF5, no MPI).
add_library(cofsweep_observe
  observe/yield_locus.cpp
  observe/statistics.cpp
  observe/shear_curve.cpp
  observe/grouping.cpp
  observe/calibration_targets.cpp)
target_link_libraries(cofsweep_observe PUBLIC cofsweep_measured cofsweep_common)

# shear: the shear cell and its test protocol, on top of the engine and the servo.
add_library(cofsweep_shear shear/cell_geometry.cpp shear/protocol.cpp shear/snapshot_frame.cpp)
target_link_libraries(cofsweep_shear PUBLIC cofsweep_dem cofsweep_servo cofsweep_observe)

# config: the schema, case and sweep configs (TOML), STL meshes (no HDF5, no MPI).
set(quick_default ${CMAKE_SOURCE_DIR}/configs/quick-default.toml)
file(READ ${quick_default} COFSWEEP_QUICK_DEFAULT_TOML)
configure_file(io/config/quick_default_sweep.h.in ${CMAKE_CURRENT_BINARY_DIR}/config/quick_default_sweep.h @ONLY)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${quick_default})
add_library(cofsweep_config io/config/schema.cpp io/config/case_config.cpp io/config/sweep_config.cpp io/config/stl.cpp)
target_include_directories(cofsweep_config PUBLIC ${COFSWEEP_IO_INCLUDE})
target_link_libraries(cofsweep_config PUBLIC cofsweep_shear cofsweep_common tomlplusplus::tomlplusplus)
target_include_directories(cofsweep_config PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/config)

# store: the HDF5 archive, its journal and crash safety, and what crosses processes.
add_library(cofsweep_store io/store/archive.cpp io/store/tracked_file.cpp io/store/sweep_archive.cpp
                          io/store/output_path.cpp io/store/snapshots.cpp)
target_include_directories(cofsweep_store PUBLIC ${COFSWEEP_IO_INCLUDE})
target_link_libraries(cofsweep_store PUBLIC cofsweep_config cofsweep_shear Boost::serialization ${HDF5_C_HL_LIBRARIES} ${HDF5_C_LIBRARIES}
                                             ZLIB::ZLIB)
target_include_directories(cofsweep_store SYSTEM PUBLIC ${HDF5_C_INCLUDE_DIRS})
target_compile_definitions(cofsweep_store PUBLIC ${HDF5_C_DEFINITIONS} PRIVATE COFSWEEP_VERSION="${PROJECT_VERSION}")

# plot: SVG line charts without dependencies.
add_library(cofsweep_plot plot/svg_plot.cpp)
target_include_directories(cofsweep_plot PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})

# fit: Bayesian calibration of the contact parameters against measured features, ask/tell
# (docs/fit.md). Eigen only: no engine, no MPI, no HDF5.
add_library(cofsweep_fit
  fit/calibration.cpp
  fit/design.cpp
  fit/distributions.cpp
  fit/gaussian_process.cpp
  fit/minimize.cpp
  fit/posterior.cpp
  fit/seed_scatter.cpp)
target_include_directories(cofsweep_fit PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(cofsweep_fit PUBLIC Eigen3::Eigen)

# ensemble: the MPI master/worker runner.
add_library(cofsweep_ensemble ensemble/case_execution.cpp ensemble/launcher.cpp ensemble/runner.cpp)
target_link_libraries(cofsweep_ensemble PUBLIC cofsweep_store cofsweep_config cofsweep_shear Boost::mpi
                                                Boost::serialization MPI::MPI_CXX)

# calibrate: the fit's domain logic between the calibration (fit) and the command line: the
# objectives and priors, the measured levels, the fit as a case source of the ensemble, the
# typed /fit record. Shared by `cofsweep fit` and `cofsweep diagnose`.
add_library(cofsweep_calibrate calibrate/objective.cpp calibrate/candidates.cpp calibrate/measured_levels.cpp calibrate/fit_source.cpp
                               calibrate/fit_record.cpp calibrate/diagnosis.cpp)
target_include_directories(cofsweep_calibrate PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(cofsweep_calibrate PUBLIC cofsweep_ensemble cofsweep_store cofsweep_config cofsweep_observe
                                                cofsweep_measured cofsweep_fit)

# app: the command line.
add_subdirectory(app)

