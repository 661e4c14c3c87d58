# The engine as a callable library: install demcal to a scratch prefix, build examples/api as an
# outside project with find_package(demcal), and run it.
add_test(NAME api:installed_package_example COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/build_example.sh
  ${CMAKE_BINARY_DIR} ${CMAKE_SOURCE_DIR}/examples/api ${CMAKE_BINARY_DIR}/api_example)
set_tests_properties(api:installed_package_example PROPERTIES LABELS integration)
