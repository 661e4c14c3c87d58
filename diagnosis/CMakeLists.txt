# demcal::diagnosis - the statistics of the sim-to-real gap (docs/diagnosis.md): observations and
# their groups, validation uncertainty, significance tests, the holdout split and the scoring of
# candidate effects are pure numbers (util, Eigen and nlohmann-json only, tested without a
# simulation); diagnose.cpp wires them to the experiments (the calibrated model's predictions,
# each run in the store) for `demcal diagnose`.
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
add_library(demcal_diagnosis src/observations.cpp src/distributions.cpp src/statistics.cpp
  src/scoring.cpp src/holdout.cpp src/effect_search.cpp src/identifiability.cpp src/diagnose.cpp)
add_library(demcal::diagnosis ALIAS demcal_diagnosis)
set_target_properties(demcal_diagnosis PROPERTIES EXPORT_NAME diagnosis
  OUTPUT_NAME demcal_diagnosis)
target_include_directories(demcal_diagnosis PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(demcal_diagnosis PUBLIC demcal_util Eigen3::Eigen nlohmann_json::nlohmann_json
  demcal_calibration demcal_experiments demcal_db PRIVATE demcal_warnings)
install(TARGETS demcal_diagnosis EXPORT demcalTargets)
install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
