demcal_add_test(test_surrogate LABEL unit
  SOURCES test_basis.cpp test_fit.cpp test_diagnostics.cpp test_serialization.cpp
          test_distributions.cpp
  LIBS demcal_surrogate)
