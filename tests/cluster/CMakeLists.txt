# The MPI executor (cluster/, docs/cluster.md) as a user runs it: `mpirun --oversubscribe
# --allow-run-as-root -np 3 demcal campaigns run ... --executor mpi` on the analytic campaign,
# against the local executor's store, a worker rank killed mid-campaign and the resume, and bad
# input. Built only when MPI was found (this suite is named after the cluster module).
if(TARGET demcal AND MPIEXEC_EXECUTABLE)
  demcal_add_test(test_cluster_mpi LABEL integration SOURCES test_mpi_campaign.cpp
    LIBS demcal_calibration)
  target_include_directories(test_cluster_mpi PRIVATE ${CMAKE_SOURCE_DIR}/tests/calibration)
  target_compile_definitions(test_cluster_mpi PRIVATE DEMCAL_EXE="$<TARGET_FILE:demcal>"
    DEMCAL_MPIEXEC="${MPIEXEC_EXECUTABLE}")
  add_dependencies(test_cluster_mpi demcal)
endif()
