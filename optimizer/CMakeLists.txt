# demcal::optimizer - calibration of response models against measured targets (issue 5).
# Depends only on util, Eigen, NLopt and Ipopt; response models come in through the abstract
# ResponseModel interface, so neither the engine nor the surrogate module is needed here.
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(NLopt 2.7 REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(IPOPT REQUIRED IMPORTED_TARGET ipopt)

add_library(demcal_optimizer
  src/response_model.cpp
  src/problem.cpp
  src/formulation.cpp
  src/nlopt_backend.cpp
  src/ipopt_backend.cpp
  src/solver.cpp
  src/report.cpp)
add_library(demcal::optimizer ALIAS demcal_optimizer)
set_target_properties(demcal_optimizer PROPERTIES EXPORT_NAME optimizer
  OUTPUT_NAME demcal_optimizer)
target_include_directories(demcal_optimizer PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
# Eigen types appear in the public headers. NLopt and Ipopt are implementation details: their
# imported targets (include directories treated as SYSTEM, so their headers cannot trip
# -Werror) are used for the build only. An installed static archive still needs the solver
# libraries on the consumer's link line, so the install interface names them as plain
# libraries, which keeps the exported set free of targets that demcalConfig.cmake does not
# import.
target_link_libraries(demcal_optimizer
  PUBLIC demcal_util Eigen3::Eigen
  PRIVATE demcal_warnings $<BUILD_INTERFACE:NLopt::nlopt> $<BUILD_INTERFACE:PkgConfig::IPOPT>)
get_target_property(DEMCAL_OPTIMIZER_TYPE demcal_optimizer TYPE)
if(DEMCAL_OPTIMIZER_TYPE STREQUAL "STATIC_LIBRARY")
  set(DEMCAL_OPTIMIZER_INSTALL_LIBS nlopt ${IPOPT_LIBRARIES})
  foreach(lib IN LISTS DEMCAL_OPTIMIZER_INSTALL_LIBS)
    target_link_libraries(demcal_optimizer INTERFACE $<INSTALL_INTERFACE:${lib}>)
  endforeach()
  # Only the directories the compiler does not search anyway (Debian's ipopt.pc lists GCC's own).
  set(DEMCAL_IMPLICIT_DIRS "")
  foreach(dir IN LISTS CMAKE_CXX_IMPLICIT_LINK_DIRECTORIES)
    get_filename_component(dir "${dir}" REALPATH)
    list(APPEND DEMCAL_IMPLICIT_DIRS "${dir}")
  endforeach()
  foreach(dir IN LISTS IPOPT_LIBRARY_DIRS)
    get_filename_component(real "${dir}" REALPATH)
    if(NOT real IN_LIST DEMCAL_IMPLICIT_DIRS)
      target_link_directories(demcal_optimizer INTERFACE $<INSTALL_INTERFACE:${real}>)
    endif()
  endforeach()
endif()
install(TARGETS demcal_optimizer EXPORT demcalTargets)
install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
