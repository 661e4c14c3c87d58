# demcal::doe - designs of experiments in coded units and the factor coding (issue 5).
# Depends on util only; never on the engine.
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
add_library(demcal_doe src/factor.cpp src/design.cpp src/plackett_burman.cpp src/box_behnken.cpp
  src/composite.cpp src/latin_hypercube.cpp)
add_library(demcal::doe ALIAS demcal_doe)
set_target_properties(demcal_doe PROPERTIES EXPORT_NAME doe OUTPUT_NAME demcal_doe)
target_include_directories(demcal_doe PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(demcal_doe PUBLIC demcal_util Eigen3::Eigen PRIVATE demcal_warnings)
install(TARGETS demcal_doe EXPORT demcalTargets)
install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
