# Virtual experiments (experiments/): FT4 geometry, kinematics, measurement and protocol.
demcal_add_test(test_experiments_blade LABEL unit SOURCES test_ft4_blade.cpp
  LIBS demcal_experiments)
demcal_add_test(test_experiments_unit LABEL unit SOURCES test_ft4_units.cpp
  LIBS demcal_experiments)
demcal_add_test(test_experiments_ft4 LABEL integration SOURCES test_ft4_micro.cpp
  LIBS demcal_experiments)
if(TARGET demcal)
  demcal_add_test(test_experiments_calibrate LABEL integration SOURCES test_calibrate_micro.cpp
    LIBS demcal_experiments)
  target_compile_definitions(test_experiments_calibrate PRIVATE DEMCAL_EXE="$<TARGET_FILE:demcal>")
  add_dependencies(test_experiments_calibrate demcal)
endif()
demcal_add_test(test_experiments_dataset LABEL unit SOURCES test_dataset.cpp test_import.cpp
  LIBS demcal_experiments)
if(TARGET demcal)
  demcal_add_test(test_experiments_import_cli LABEL integration SOURCES test_import_cli.cpp
    LIBS demcal_experiments)
  target_compile_definitions(test_experiments_import_cli PRIVATE DEMCAL_EXE="$<TARGET_FILE:demcal>")
  add_dependencies(test_experiments_import_cli demcal)
endif()
# The paddle mixer (docs/mixer.md): observables and geometry, then the micro protocol and CLI.
demcal_add_test(test_experiments_mixer_unit LABEL unit SOURCES test_mixer_units.cpp
  LIBS demcal_experiments)
demcal_add_test(test_experiments_mixer LABEL integration SOURCES test_mixer_micro.cpp
  LIBS demcal_experiments)
if(TARGET demcal)
  target_compile_definitions(test_experiments_mixer PRIVATE DEMCAL_EXE="$<TARGET_FILE:demcal>")
  add_dependencies(test_experiments_mixer demcal)
endif()
# The effect library (docs/effects.md) and the truth generator `demcal synth` (docs/truth.md).
demcal_add_test(test_experiments_effects_unit LABEL unit SOURCES test_effects_units.cpp
  LIBS demcal_experiments)
demcal_add_test(test_experiments_effects LABEL integration SOURCES test_effects_micro.cpp
  LIBS demcal_experiments)
if(TARGET demcal)
  demcal_add_test(test_experiments_synth LABEL integration SOURCES test_synth_micro.cpp
    LIBS demcal_experiments)
  target_compile_definitions(test_experiments_synth PRIVATE DEMCAL_EXE="$<TARGET_FILE:demcal>")
  add_dependencies(test_experiments_synth demcal)
endif()
demcal_add_test(test_experiments_twins LABEL unit SOURCES test_twins.cpp LIBS demcal_experiments)
# The simulator kinds of experiments/ (docs/calibration.md, "The mixer simulator"; effects in the
# ft4 and mixer simulators): one executable, its reading and validation cases labelled unit and
# its micro runs integration (one discovery per Catch tag).
add_executable(test_experiments_simulators test_mixer_simulator.cpp test_simulator_effects.cpp
  $<TARGET_OBJECTS:demcal_catch_main>)
target_link_libraries(test_experiments_simulators PRIVATE Catch2::Catch2 demcal_warnings
  demcal_experiments)
target_include_directories(test_experiments_simulators PRIVATE ${CMAKE_SOURCE_DIR}/tests)
target_compile_definitions(test_experiments_simulators PRIVATE
  DEMCAL_SOURCE_DIR="${CMAKE_SOURCE_DIR}" DEMCAL_BINARY_DIR="${CMAKE_BINARY_DIR}")
catch_discover_tests(test_experiments_simulators TEST_SPEC "[unit]"
  TEST_PREFIX "test_experiments_simulators_unit:" PROPERTIES LABELS unit
  WORKING_DIRECTORY ${CMAKE_BINARY_DIR})
catch_discover_tests(test_experiments_simulators TEST_SPEC "[integration]"
  TEST_PREFIX "test_experiments_simulators:" PROPERTIES LABELS integration
  WORKING_DIRECTORY ${CMAKE_BINARY_DIR})
