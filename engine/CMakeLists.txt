add_library(demcal_engine src/material.cpp src/particles.cpp src/walls.cpp src/neighbor.cpp
  src/contact_laws.cpp src/simulation.cpp src/scenario.cpp src/output.cpp src/mesh.cpp src/vtk.cpp)
add_library(demcal::engine ALIAS demcal_engine)
set_target_properties(demcal_engine PROPERTIES EXPORT_NAME engine OUTPUT_NAME demcal_engine)
target_include_directories(demcal_engine PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(demcal_engine PUBLIC demcal_util OpenMP::OpenMP_CXX PRIVATE demcal_warnings)
# The contact loop is the hot path; IEEE semantics are kept (no -ffast-math) so that a run is
# reproducible bit for bit.
target_compile_options(demcal_engine PRIVATE -O3)
install(TARGETS demcal_engine EXPORT demcalTargets)
install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
