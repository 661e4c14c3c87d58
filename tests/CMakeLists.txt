# Catch2 v2 suites, registered with CTest through catch_discover_tests and labelled:
#   unit    - fast, no simulation beyond a few contacts
#   physics - analytic verification of the engine (seconds)
#   integration - the demcal executable end to end on micro inputs
#   slow    - long suites, excluded from CI (.ci/run runs `ctest -LE slow`)
find_package(Catch2 2 REQUIRED)
include(Catch)

add_library(demcal_catch_main OBJECT catch_main.cpp)
target_link_libraries(demcal_catch_main PUBLIC Catch2::Catch2)

# demcal_add_test(<name> LABEL <label> SOURCES <files...> LIBS <targets...>)
function(demcal_add_test name)
  cmake_parse_arguments(T "" "LABEL" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${T_SOURCES} $<TARGET_OBJECTS:demcal_catch_main>)
  target_link_libraries(${name} PRIVATE Catch2::Catch2 demcal_warnings ${T_LIBS})
  target_include_directories(${name} PRIVATE ${CMAKE_SOURCE_DIR}/tests)
  target_compile_definitions(${name} PRIVATE DEMCAL_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
    DEMCAL_BINARY_DIR="${CMAKE_BINARY_DIR}")
  catch_discover_tests(${name} TEST_PREFIX "${name}:" PROPERTIES LABELS ${T_LABEL}
    WORKING_DIRECTORY ${CMAKE_BINARY_DIR})
endfunction()

file(GLOB DEMCAL_TEST_DIRS LIST_DIRECTORIES true ${CMAKE_CURRENT_SOURCE_DIR}/*)
foreach(dir IN LISTS DEMCAL_TEST_DIRS)
  get_filename_component(suite ${dir} NAME)
  # A suite named after a module is built only when that module is.
  if(IS_DIRECTORY ${dir} AND EXISTS ${dir}/CMakeLists.txt AND
     (TARGET demcal_${suite} OR NOT suite IN_LIST DEMCAL_ALL_MODULES))
    add_subdirectory(${dir})
  endif()
endforeach()
