add_library(demcal_util src/json_input.cpp src/format.cpp src/svg.cpp)
add_library(demcal::util ALIAS demcal_util)
set_target_properties(demcal_util PROPERTIES EXPORT_NAME util OUTPUT_NAME demcal_util)
target_include_directories(demcal_util PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(demcal_util PUBLIC nlohmann_json::nlohmann_json PRIVATE demcal_warnings)
target_compile_definitions(demcal_util PRIVATE DEMCAL_VERSION="${PROJECT_VERSION}"
  DEMCAL_GIT_REVISION="${DEMCAL_GIT_REVISION}")
install(TARGETS demcal_util demcal_warnings EXPORT demcalTargets)
install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
