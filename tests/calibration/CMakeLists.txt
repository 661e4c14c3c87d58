# The calibration loop (calibration/): the simulator interface, campaign files and the whole loop
# in-process on the analytic simulator, against real stores in temporary directories.
demcal_add_test(test_calibration LABEL unit
  SOURCES test_simulator.cpp test_config.cpp test_campaign.cpp test_compare.cpp test_report.cpp
    test_parallelism.cpp
  LIBS demcal_calibration)

# `demcal campaigns run` as a user runs it: the executable in a child process (exit statuses,
# the last stdout line, SIGKILL and resume, bad input leaving no row).
if(TARGET demcal)
  demcal_add_test(test_calibration_cli LABEL integration
    SOURCES test_campaign_cli.cpp test_compare_cli.cpp LIBS demcal_calibration)
  target_compile_definitions(test_calibration_cli PRIVATE DEMCAL_EXE="$<TARGET_FILE:demcal>")
  add_dependencies(test_calibration_cli demcal)
  # Building the calibration suite builds both executables, so that `ctest -R calibration` after
  # `cmake --build --target test_calibration` finds every test it lists.
  add_dependencies(test_calibration test_calibration_cli)
endif()
