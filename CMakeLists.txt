cmake_minimum_required(VERSION 3.25)
project(demcal VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(DEMCAL_WERROR "Treat warnings as errors" ON)
option(DEMCAL_BUILD_TESTS "Build the Catch2 test suites" ON)
option(DEMCAL_NATIVE "Tune for the build machine (-march=native)" OFF)
# libFuzzer targets of the input readers (tests/fuzz/, built and run by tests/fuzz/run.sh): clang
# only, and every library is then compiled with libFuzzer's coverage, ASan and UBSan.
option(DEMCAL_FUZZ "Build the libFuzzer targets in tests/fuzz (clang)" OFF)
if(DEMCAL_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "DEMCAL_FUZZ needs clang for libFuzzer, e.g. "
      "-DCMAKE_CXX_COMPILER=clang++-14 (tests/fuzz/run.sh sets it)")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined
    -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
set(CMAKE_LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)
set(CMAKE_ARCHIVE_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)

# Warnings are applied per target through this interface library so that
# third-party headers (Eigen, Ipopt) included as SYSTEM do not trip -Werror.
add_library(demcal_warnings INTERFACE)
target_compile_options(demcal_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow
  -Wnon-virtual-dtor -Wcast-align -Wunused -Woverloaded-virtual
  -Wdouble-promotion -Wimplicit-fallthrough $<$<BOOL:${DEMCAL_WERROR}>:-Werror>)
if(DEMCAL_NATIVE)
  add_compile_options(-march=native)
endif()

find_package(OpenMP REQUIRED COMPONENTS CXX)
# The MPI executor (cluster/, docs/cluster.md) is optional: without MPI the build is complete and
# `--executor mpi` fails with a message saying so. -DDEMCAL_MPI=OFF builds without it even where
# MPI is installed. Only the C API is used, found through the C++ compiler (the project enables no
# C language); MPI_CXX_SKIP_MPICXX keeps the removed MPI-2 C++ bindings out.
option(DEMCAL_MPI "Build the MPI executor (cluster/) when MPI is found" ON)
set(DEMCAL_HAVE_MPI OFF)
if(DEMCAL_MPI)
  set(MPI_CXX_SKIP_MPICXX ON CACHE BOOL "No MPI C++ bindings (demcal uses the C API)")
  find_package(MPI COMPONENTS CXX)
  if(MPI_CXX_FOUND)
    set(DEMCAL_HAVE_MPI ON)
  else()
    message(STATUS "MPI not found: building without the MPI executor (apt-get install openmpi-bin "
      "libopenmpi-dev)")
  endif()
endif()
find_package(nlohmann_json 3.10 REQUIRED)

# The revision is baked in so every stored run names the code that produced it.
execute_process(COMMAND git rev-parse --short=12 HEAD WORKING_DIRECTORY ${CMAKE_SOURCE_DIR}
  OUTPUT_VARIABLE DEMCAL_GIT_REVISION OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
if(NOT DEMCAL_GIT_REVISION)
  set(DEMCAL_GIT_REVISION "unknown")
endif()

include(GNUInstallDirs)

# Modules in dependency order (DEVELOPERS.md): each is one CMake library.
set(DEMCAL_ALL_MODULES util engine doe surrogate optimizer db calibration cluster experiments
  diagnosis)
set(DEMCAL_MODULES util engine doe surrogate optimizer db calibration cluster experiments
  diagnosis)
# Developers may build a subset while other modules are in progress: -DDEMCAL_ONLY="util;engine".
set(DEMCAL_ONLY "" CACHE STRING "Build only these modules (empty: all)")
if(DEMCAL_ONLY)
  set(DEMCAL_MODULES ${DEMCAL_ONLY})
endif()
foreach(module IN LISTS DEMCAL_MODULES)
  if(EXISTS ${CMAKE_SOURCE_DIR}/${module}/CMakeLists.txt)
    add_subdirectory(${module})
  endif()
endforeach()
add_subdirectory(cli)

if(DEMCAL_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
add_subdirectory(bench)

# Installed CMake package: find_package(demcal) gives demcal::util and demcal::engine.
include(CMakePackageConfigHelpers)
install(EXPORT demcalTargets NAMESPACE demcal:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/demcal)
configure_package_config_file(cmake/demcalConfig.cmake.in
  ${CMAKE_BINARY_DIR}/demcalConfig.cmake INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/demcal)
write_basic_package_version_file(${CMAKE_BINARY_DIR}/demcalConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_BINARY_DIR}/demcalConfig.cmake ${CMAKE_BINARY_DIR}/demcalConfigVersion.cmake
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/demcal)
