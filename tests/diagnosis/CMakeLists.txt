demcal_add_test(test_diagnosis_stats LABEL unit
  SOURCES test_distributions.cpp test_observations.cpp test_statistics.cpp test_false_alarms.cpp
          test_holdout.cpp test_scoring.cpp test_effect_search.cpp test_identifiability.cpp
  LIBS demcal_diagnosis)
# `demcal diagnose` end to end at the micro preset (runs the executable and the synth command).
if(TARGET demcal)
  demcal_add_test(test_diagnose_cli LABEL integration SOURCES test_diagnose_cli.cpp
    LIBS demcal_experiments)
  target_compile_definitions(test_diagnose_cli PRIVATE DEMCAL_EXE="$<TARGET_FILE:demcal>")
  add_dependencies(test_diagnose_cli demcal)
endif()
# Three cases of the validation suite (bench/diagnosis/, docs/diagnosis.md, "In CI"), the
# suite's null, rate_dependence and out_of_library truths at a smaller design
# (tests/diagnosis/cases: tip speeds 100 and 40 mm/s, a 12 mm stroke, the rate dependence at the
# top of its range), each synthesised, diagnosed without the truth with two candidate effects
# and scored: no false alarm on the null case, the effect ranked first on the one-effect case,
# not_explained on the out-of-library case. At most 4 minutes each on 2 cores: the
# out-of-library case, whose gap is 5 to 10 u_val and whose search adds a joint point for its
# two effects, uses a 10 mm stroke. Replicas: 4 where a gap must be found, since a u_seed from
# fewer has too few degrees of freedom for a z of 5 to 6 to be significant (Eq. 3c; with 3 and
# 2 replicas the global p was 0.06 and 0.15); the null case needs no power, 3.
set(replicas_null 3)
set(replicas_rate_dependence 4)
set(replicas_out_of_library 4)
if(TARGET demcal)
  foreach(case null rate_dependence out_of_library)
    add_test(NAME diagnosis:validation_${case}
      COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/validation_case.sh ${case})
    set_tests_properties(diagnosis:validation_${case} PROPERTIES LABELS integration TIMEOUT 900
      ENVIRONMENT "DEMCAL=$<TARGET_FILE:demcal>;DEMCAL_BENCH_CASES=${CMAKE_CURRENT_SOURCE_DIR}/cases;DEMCAL_BENCH_CANDIDATES=rate_dependence,wall_adhesion;DEMCAL_BENCH_REPLICAS=${replicas_${case}};DEMCAL_BENCH_REALISED=0")
  endforeach()
endif()
