# The findings saved by the fuzzers, replayed through their readers on every build.
if(TARGET demcal_experiments)
  demcal_add_test(test_fuzz_findings LABEL unit SOURCES test_findings.cpp LIBS demcal_experiments)
endif()

# libFuzzer targets of the input readers (docs/reliability.md), built only with -DDEMCAL_FUZZ=ON
# and clang; tests/fuzz/run.sh configures build-fuzz/, builds them and runs each for a bounded
# time. They are not CTest tests: a fuzzing run has no fixed end.
if(DEMCAL_FUZZ)
  # The experiments readers are linked from their own sources, not from demcal_experiments: the
  # readers need none of the simulations, and instrumenting only them keeps the fuzz build short.
  # The list is the closure of what the readers call (dataset, CSV import, materials, parameters
  # and the blade and flow-energy helpers they use).
  set(DEMCAL_READERS_DIR ${CMAKE_SOURCE_DIR}/experiments/src)
  add_library(demcal_fuzz_readers STATIC
    ${DEMCAL_READERS_DIR}/dataset.cpp ${DEMCAL_READERS_DIR}/import.cpp
    ${DEMCAL_READERS_DIR}/materials.cpp ${DEMCAL_READERS_DIR}/ft4_parameters.cpp
    ${DEMCAL_READERS_DIR}/ft4_blade.cpp ${DEMCAL_READERS_DIR}/ft4_measure.cpp)
  target_include_directories(demcal_fuzz_readers PUBLIC ${CMAKE_SOURCE_DIR}/experiments/include
    PRIVATE ${DEMCAL_READERS_DIR})
  target_compile_definitions(demcal_fuzz_readers PRIVATE
    DEMCAL_DATA_DIR="${CMAKE_SOURCE_DIR}/experiments/data" DEMCAL_INSTALLED_DATA_DIR="")
  target_link_libraries(demcal_fuzz_readers PUBLIC demcal_util demcal_engine demcal_calibration
    nlohmann_json::nlohmann_json PRIVATE demcal_warnings)

  set(DEMCAL_FUZZ_TARGETS)
  foreach(reader scenario parameters stl csv dataset)
    add_executable(fuzz_${reader} fuzz_${reader}.cpp)
    target_link_libraries(fuzz_${reader} PRIVATE demcal_warnings demcal_fuzz_readers)
    target_link_options(fuzz_${reader} PRIVATE -fsanitize=fuzzer)
    list(APPEND DEMCAL_FUZZ_TARGETS fuzz_${reader})
  endforeach()
  add_custom_target(fuzz_targets DEPENDS ${DEMCAL_FUZZ_TARGETS})
endif()
