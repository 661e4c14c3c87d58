demcal_add_test(test_engine_unit LABEL unit
  SOURCES test_laws.cpp test_geometry.cpp test_input.cpp LIBS demcal_engine)
demcal_add_test(test_engine_physics LABEL physics
  SOURCES test_chung_ooi.cpp test_dynamics.cpp test_determinism.cpp test_eepa.cpp test_mesh_walls.cpp test_pairs.cpp test_checkpoint.cpp test_energy_budget.cpp test_mixed_laws.cpp LIBS demcal_engine)
demcal_add_test(test_engine_mesh LABEL unit SOURCES test_mesh.cpp LIBS demcal_engine)
demcal_add_test(test_engine_vtk LABEL unit SOURCES test_vtk.cpp LIBS demcal_engine)
demcal_add_test(test_engine_protocol LABEL physics SOURCES test_protocol.cpp LIBS demcal_engine)
