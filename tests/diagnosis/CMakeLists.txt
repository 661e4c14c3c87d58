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
# Three micro cases of the validation suite (bench/diagnosis/, docs/diagnosis.md): a null case, one
# effect and a truth-only perturbation, each synthesised and diagnosed without the truth, with two
# candidate effects (about 1, 4.5 and 4.5 minutes on 2 cores).
if(TARGET demcal)
  foreach(validation_case null rate_dependence out_of_library)
    add_test(NAME diagnosis:validation_${validation_case}
      COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/validation_case.sh ${validation_case})
    set_tests_properties(diagnosis:validation_${validation_case} PROPERTIES
      LABELS integration TIMEOUT 600
      ENVIRONMENT "DEMCAL=$<TARGET_FILE:demcal>;DEMCAL_BENCH_CANDIDATES=rate_dependence,wall_adhesion")
  endforeach()
endif()
