# demcal::experiments - virtual lab tests on the engine: the FT4 Basic Flow Energy test (issue 4),
# the paddle mixer, measurement models, materials and datasets. Implements the calibration
# Simulator interface, so the campaign loop can drive DEM without knowing the engine.
find_package(nlohmann_json REQUIRED)
file(GLOB DEMCAL_EXPERIMENTS_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/src/effects/*.cpp)
add_library(demcal_experiments ${DEMCAL_EXPERIMENTS_SOURCES})
add_library(demcal::experiments ALIAS demcal_experiments)
set_target_properties(demcal_experiments PROPERTIES EXPORT_NAME experiments
  OUTPUT_NAME demcal_experiments)
target_include_directories(demcal_experiments PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_compile_definitions(demcal_experiments PRIVATE
  DEMCAL_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data"
  DEMCAL_INSTALLED_DATA_DIR="${CMAKE_INSTALL_FULL_DATADIR}/demcal")
target_link_libraries(demcal_experiments
  PUBLIC demcal_util demcal_engine demcal_calibration nlohmann_json::nlohmann_json
  PRIVATE demcal_warnings)
install(TARGETS demcal_experiments EXPORT demcalTargets)
install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(DIRECTORY data/ DESTINATION ${CMAKE_INSTALL_DATADIR}/demcal)
