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
# The null case of the validation suite (bench/diagnosis/, docs/diagnosis.md): data synthesised
# from the model itself with noise only, diagnosed without the truth, must show no significant
# gap (about 2 minutes on 2 cores). The one-effect and out-of-library cases are 75 simulations,
# 9 minutes each on 2 cores at the micro preset, so they run in the bench suite, not here.
if(TARGET demcal)
  add_test(NAME diagnosis:validation_null
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/validation_case.sh null)
  set_tests_properties(diagnosis:validation_null PROPERTIES LABELS integration TIMEOUT 600
    ENVIRONMENT "DEMCAL=$<TARGET_FILE:demcal>;DEMCAL_BENCH_CANDIDATES=rate_dependence,wall_adhesion")
endif()
