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
