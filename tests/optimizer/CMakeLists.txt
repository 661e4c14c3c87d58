demcal_add_test(test_optimizer LABEL unit
  SOURCES test_problem.cpp test_algorithms.cpp test_tolerance_set.cpp test_robustness.cpp
  LIBS demcal_optimizer)
