cmake_minimum_required(VERSION 3.25)
project(cofsweep VERSION 0.1.0 LANGUAGES C CXX)  # C is needed by FindHDF5

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

# x86-64-v3 (AVX2, FMA) runs on every x86 server of the last decade, including the CI
# machine; set COFSWEEP_MARCH=native for a binary tuned to the build host only.
set(COFSWEEP_MARCH "x86-64-v3" CACHE STRING "value of -march for Release builds")
option(COFSWEEP_SANITIZE "build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(COFSWEEP_WERROR "treat warnings as errors" ON)
option(COFSWEEP_BUILD_TESTS "build the test suite" ON)
option(COFSWEEP_BUILD_BENCHMARKS "build the Google Benchmark micro-benchmarks" ON)

# -fno-math-errno, -fno-trapping-math: sqrt need not set errno and floating-point
# operations may be computed speculatively, so the branch-free contact loops vectorise.
# Nothing here reads errno or floating-point exception flags; results stay IEEE exact.
set(CMAKE_CXX_FLAGS_RELEASE "-O3 -DNDEBUG -fno-math-errno -fno-trapping-math")
if(CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64" AND COFSWEEP_MARCH)
  string(APPEND CMAKE_CXX_FLAGS_RELEASE " -march=${COFSWEEP_MARCH} -mtune=generic")
endif()
add_compile_options(-Wall -Wextra -Wpedantic)
# Parameter structs are initialised with designated initialisers that name only what
# differs from the defaults; -Wextra's missing-field-initializers would flag each omitted
# member (GCC 12 does so even for designated initialisers).
add_compile_options(-Wno-missing-field-initializers)
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
  # GCC 12 reports false -Wrestrict positives inside std::string operator+ (GCC bug 105329).
  add_compile_options(-Wno-restrict)
endif()
if(COFSWEEP_WERROR)
  add_compile_options(-Werror)
endif()
if(COFSWEEP_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(MPI REQUIRED COMPONENTS CXX)
find_package(Boost 1.74 REQUIRED COMPONENTS mpi serialization)
find_package(HDF5 REQUIRED COMPONENTS C HL)  # HL: dimension scales (H5DS)
find_package(ZLIB REQUIRED)  # CRC-32 of the journal records
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(CLI11 REQUIRED)
find_package(tomlplusplus REQUIRED)
find_package(Threads REQUIRED)

include(GNUInstallDirs)
add_subdirectory(src)

# Install: the binary, the man page and the bash completion (src/app), and beside them
# the ready configs, the Slurm scripts and the documents, in the standard places under
# the prefix (tests/app/test_install.sh installs into a temporary one and runs it).
install(DIRECTORY configs/ DESTINATION ${CMAKE_INSTALL_DATADIR}/cofsweep/configs FILES_MATCHING PATTERN "*.toml")
install(DIRECTORY examples/ DESTINATION ${CMAKE_INSTALL_DATADIR}/cofsweep/examples FILES_MATCHING PATTERN "*.toml")
install(PROGRAMS slurm/sweep.sbatch slurm/sweep-array.sbatch slurm/merge.sbatch
        DESTINATION ${CMAKE_INSTALL_DATADIR}/cofsweep/slurm)
install(FILES slurm/README.md DESTINATION ${CMAKE_INSTALL_DATADIR}/cofsweep/slurm)
install(FILES README.md DESTINATION ${CMAKE_INSTALL_DOCDIR})
install(DIRECTORY docs/ DESTINATION ${CMAKE_INSTALL_DOCDIR})

# A Debian package of the same files: cpack -G DEB in build/ (dependencies found by
# dpkg-shlibdeps; mpirun comes from openmpi-bin).
set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME cofsweep)
set(CPACK_PACKAGE_CONTACT "cofsweep developers <cofsweep@localhost>")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "coefficient of friction of granular materials from DEM sweeps of a shear tester")
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
set(CPACK_DEBIAN_PACKAGE_DEPENDS "openmpi-bin")
set(CPACK_DEBIAN_PACKAGE_SECTION science)
include(CPack)

if(COFSWEEP_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
# bench/ builds bench_fit with the tests too (bench/CMakeLists.txt); the rest only with
# COFSWEEP_BUILD_BENCHMARKS.
if((COFSWEEP_BUILD_BENCHMARKS OR COFSWEEP_BUILD_TESTS) AND EXISTS ${CMAKE_SOURCE_DIR}/bench/CMakeLists.txt)
  add_subdirectory(bench)
endif()
