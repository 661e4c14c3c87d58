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
