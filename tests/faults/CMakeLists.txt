# Faults (docs/reliability.md): the demcal executable interrupted, killed, run twice on one store,
# on a full disk and on a read-only store, with runs that fail mid-campaign. Process-level, hence
# integration; each test is seconds long.
if(TARGET demcal AND TARGET demcal_calibration)
  find_package(SQLite3 REQUIRED)
  demcal_add_test(test_faults LABEL integration SOURCES test_faults.cpp
    LIBS demcal_calibration SQLite::SQLite3)
  target_compile_definitions(test_faults PRIVATE DEMCAL_EXE="$<TARGET_FILE:demcal>")
  add_dependencies(test_faults demcal)

  # kill_resume.sh with 3 kills of the analytic campaign (the DEM part and 20 kills are for a run
  # by hand: tests/faults/kill_resume.sh). A fixed seed, so the kill times are the same each time.
  add_test(NAME faults:kill_resume_3 COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/kill_resume.sh 3)
  set_tests_properties(faults:kill_resume_3 PROPERTIES LABELS integration TIMEOUT 170
    ENVIRONMENT "DEMCAL=$<TARGET_FILE:demcal>;DEMCAL_FAULT_DEM_KILLS=0;DEMCAL_FAULT_SEED=1")
endif()
