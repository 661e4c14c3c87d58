# The demcal executable: parses, wires, prints. Physics and statistics live in the libraries.
# Each subcommand is one cmd_<name>.cpp registered in the table in commands.cpp.
file(GLOB DEMCAL_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_executable(demcal ${DEMCAL_CLI_SOURCES})
target_include_directories(demcal PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
# cluster (the MPI executor) exists only when MPI was found: DEMCAL_HAVE_CLUSTER says so.
foreach(module IN ITEMS util engine doe surrogate optimizer db calibration cluster experiments
    diagnosis)
  if(TARGET demcal_${module})
    target_link_libraries(demcal PRIVATE demcal_${module})
    string(TOUPPER ${module} MODULE_UPPER)
    target_compile_definitions(demcal PRIVATE DEMCAL_HAVE_${MODULE_UPPER}=1)
  endif()
endforeach()
target_link_libraries(demcal PRIVATE demcal_warnings)
install(TARGETS demcal RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
