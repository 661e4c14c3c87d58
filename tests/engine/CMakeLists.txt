demcal_add_test(test_engine_unit LABEL unit
  SOURCES test_laws.cpp test_geometry.cpp test_input.cpp LIBS demcal_engine)
demcal_add_test(test_engine_physics LABEL physics
  SOURCES test_chung_ooi.cpp test_dynamics.cpp test_determinism.cpp test_eepa.cpp test_mesh_walls.cpp test_pairs.cpp test_checkpoint.cpp test_energy_budget.cpp test_mixed_laws.cpp LIBS demcal_engine)
demcal_add_test(test_engine_mesh LABEL unit SOURCES test_mesh.cpp LIBS demcal_engine)
demcal_add_test(test_engine_vtk LABEL unit SOURCES test_vtk.cpp LIBS demcal_engine)
demcal_add_test(test_engine_protocol LABEL physics SOURCES test_protocol.cpp LIBS demcal_engine)
# The determinism tests again with OpenMP's teams limited to one thread while the engine asks for
# two (a team smaller than asked for, as OMP_DYNAMIC gives on a loaded machine): every loop that
# splits its work into per-thread ranges must still compute all of them.
add_test(NAME "engine:determinism_small_teams"
  COMMAND test_engine_physics "[determinism]" WORKING_DIRECTORY ${CMAKE_BINARY_DIR})
set_tests_properties("engine:determinism_small_teams" PROPERTIES LABELS physics
  ENVIRONMENT "OMP_THREAD_LIMIT=1")
