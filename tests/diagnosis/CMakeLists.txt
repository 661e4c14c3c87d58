demcal_add_test(test_diagnosis_stats LABEL unit
  SOURCES test_distributions.cpp test_observations.cpp test_statistics.cpp test_false_alarms.cpp
          test_holdout.cpp test_scoring.cpp test_effect_search.cpp
  LIBS demcal_diagnosis)
# `demcal diagnose` end to end at the micro preset (runs the executable and the synth command).
if(TARGET demcal)
  demcal_add_test(test_diagnose_cli LABEL integration SOURCES test_diagnose_cli.cpp
    LIBS demcal_experiments)
  target_compile_definitions(test_diagnose_cli PRIVATE DEMCAL_EXE="$<TARGET_FILE:demcal>")
  add_dependencies(test_diagnose_cli demcal)
endif()
