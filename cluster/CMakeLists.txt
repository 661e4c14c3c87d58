# demcal::cluster - campaigns across the ranks of an MPI job (docs/cluster.md): the MPI executor of
# rank 0 and the run server of the other ranks. Its own library so that calibration/ never needs
# MPI headers, and optional: without MPI it is not built and `--executor mpi` says so (exit 2).
# Not part of the installed package: a consumer would have to find the same MPI.
if(NOT DEMCAL_HAVE_MPI)
  return()
endif()
add_library(demcal_cluster src/mpi_executor.cpp)
add_library(demcal::cluster ALIAS demcal_cluster)
target_include_directories(demcal_cluster PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
# MPI::MPI_CXX (the C API through the C++ compiler, without the C++ bindings) is private: the public header names no MPI type, and only this library's sources
# include <mpi.h> (the C API: Open MPI's C++ bindings are gone since MPI-3).
target_link_libraries(demcal_cluster PUBLIC demcal_calibration demcal_db demcal_util
  PRIVATE MPI::MPI_CXX demcal_warnings)
