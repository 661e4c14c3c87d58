demcal_add_test(test_doe LABEL unit
  SOURCES test_factor.cpp test_plackett_burman.cpp test_box_behnken.cpp test_composite.cpp
          test_latin_hypercube.cpp test_design_ops.cpp
  LIBS demcal_doe)

# `demcal design` end to end: runs the executable, so it needs the whole CLI to build.
if(TARGET demcal)
  demcal_add_test(test_design_cli LABEL integration SOURCES test_design_cli.cpp
    LIBS nlohmann_json::nlohmann_json)
  target_compile_definitions(test_design_cli PRIVATE DEMCAL_EXE="$<TARGET_FILE:demcal>")
  add_dependencies(test_design_cli demcal)
endif()
