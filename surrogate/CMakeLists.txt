# demcal::surrogate - least-squares response surfaces on coded factors (issue 5).
# Depends on doe (factor coding) and util; never on the engine.
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
add_library(demcal_surrogate src/basis.cpp src/response_surface.cpp src/response_surface_json.cpp
  src/distributions.cpp)
add_library(demcal::surrogate ALIAS demcal_surrogate)
set_target_properties(demcal_surrogate PROPERTIES EXPORT_NAME surrogate OUTPUT_NAME demcal_surrogate)
target_include_directories(demcal_surrogate PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(demcal_surrogate PUBLIC demcal_doe demcal_util Eigen3::Eigen
  PRIVATE demcal_warnings)
install(TARGETS demcal_surrogate EXPORT demcalTargets)
install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
