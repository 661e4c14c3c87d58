add_library(demcal_engine src/material.cpp src/particles.cpp src/walls.cpp src/neighbor.cpp
  src/contact_laws.cpp src/simulation.cpp src/scenario.cpp src/output.cpp src/mesh.cpp src/vtk.cpp)
add_library(demcal::engine ALIAS demcal_engine)
set_target_properties(demcal_engine PROPERTIES EXPORT_NAME engine OUTPUT_NAME demcal_engine)
target_include_directories(demcal_engine PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(demcal_engine PUBLIC demcal_util OpenMP::OpenMP_CXX PRIVATE demcal_warnings)
# The contact loop is the hot path; IEEE semantics are kept (no -ffast-math) so that a run is
# reproducible bit for bit. No multiply-add is fused (-ffp-contract=off): the contact lanes
# (include/demcal/engine/lanes.hpp) then give the scalar code's bits at any vector width, and a
# build for the host gives the same forces as a generic one. -fno-math-errno lets sqrt vectorise
# (the engine never reads errno).
target_compile_options(demcal_engine PRIVATE -O3 -ffp-contract=off -fno-math-errno)
# The lanes take the host's vector width (8 doubles with AVX-512, 2 with the generic x86-64's
# SSE2), as GROMACS picks its SIMD level from the build host. OFF builds a binary for any x86-64.
option(DEMCAL_ENGINE_NATIVE "Tune the engine for the build machine's vector unit (-march=native)" ON)
if(DEMCAL_ENGINE_NATIVE AND NOT DEMCAL_NATIVE)
  target_compile_options(demcal_engine PRIVATE -march=native)
endif()
if(DEMCAL_ENGINE_NATIVE OR DEMCAL_NATIVE)
  # GCC 12's basic-block (SLP) vectoriser fuses a multiply with an add/subtract into vfmaddsub
  # (seen in the quaternion product of simulation.cpp) even under -ffp-contract=off, which gave a
  # host build other bits than a generic one. The contact lanes are explicit (lanes.hpp) and do
  # not need it.
  target_compile_options(demcal_engine PRIVATE -fno-tree-slp-vectorize)
endif()
if((DEMCAL_ENGINE_NATIVE OR DEMCAL_NATIVE) AND CMAKE_CXX_COMPILER_ID STREQUAL "GNU"
   AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
  # GCC 12's AVX-512 sqrt intrinsic (_mm512_sqrt_pd on _mm512_undefined_pd) trips these warnings
  # in code that is correct (GCC bug 105593, fixed in GCC 13).
  target_compile_options(demcal_engine PRIVATE -Wno-uninitialized -Wno-maybe-uninitialized)
endif()
install(TARGETS demcal_engine EXPORT demcalTargets)
install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
