# demcal::calibration - the campaign loop of issue 5: plan a design over the factor space, evaluate
# it through a Simulator (results committed to the run store as they finish, identical runs served
# from it), fit response surfaces, optimise, verify at the optimum with a new simulation, refine.
# Simulators are behind an abstract interface (simulator.hpp); experiments/ implements the DEM lab
# tests on the engine. This library therefore never includes or links the engine.
# Where runs are computed is behind executor.hpp: the local executor (worker threads) is here; the
# MPI executor is cluster/, so this library needs no MPI headers.
# The worker threads of --jobs. Build interface only: the installed package config does not look
# up Threads, and glibc >= 2.34 (Debian 12) has the thread functions in libc itself.
find_package(Threads REQUIRED)

add_library(demcal_calibration
  src/simulator.cpp
  src/analytic_simulator.cpp
  src/evaluator.cpp
  src/executor.cpp
  src/parallelism.cpp
  src/campaign.cpp
  src/summary.cpp
  src/config.cpp
  src/compare.cpp
  src/report.cpp
  src/batch.cpp)
add_library(demcal::calibration ALIAS demcal_calibration)
set_target_properties(demcal_calibration PROPERTIES EXPORT_NAME calibration
  OUTPUT_NAME demcal_calibration)
target_include_directories(demcal_calibration PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(demcal_calibration
  PUBLIC demcal_util demcal_doe demcal_surrogate demcal_optimizer demcal_db
  PRIVATE demcal_warnings $<BUILD_INTERFACE:Threads::Threads>)
install(TARGETS demcal_calibration EXPORT demcalTargets)
install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
