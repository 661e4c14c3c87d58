demcal_add_test(test_diagnosis_stats LABEL unit
  SOURCES test_distributions.cpp test_observations.cpp test_statistics.cpp test_false_alarms.cpp
          test_holdout.cpp test_scoring.cpp
  LIBS demcal_diagnosis)
