# The demcal executable end to end: outputs of a real scenario, and rejection of bad input with
# exit status 2 and a message naming the JSON path.
set(EXPECT ${CMAKE_CURRENT_SOURCE_DIR}/expect.sh)
set(BAD ${CMAKE_CURRENT_SOURCE_DIR}/bad)
set(DEMCAL $<TARGET_FILE:demcal>)
# The tests' common output folder exists before any of them runs, so that each also runs alone
# (`ctest -R cli:campaign_example`), not only after one that creates it.
file(MAKE_DIRECTORY ${CMAKE_BINARY_DIR}/cli_out)
function(demcal_cli_test name status pattern)
  add_test(NAME cli:${name} COMMAND ${EXPECT} ${status} ${pattern} ${ARGN})
  set_tests_properties(cli:${name} PROPERTIES LABELS integration)
endfunction()

demcal_cli_test(simulate_test1 0 "completed after 3000 steps"
  ${DEMCAL} simulate --scenario ${CMAKE_SOURCE_DIR}/examples/chung_ooi/test1_two_spheres.json
  --out ${CMAKE_BINARY_DIR}/cli_out/test1)
add_test(NAME cli:simulate_outputs COMMAND bash -c
  "head -1 particles.csv | grep -qx 't,id,x,y,z,vx,vy,vz,wx,wy,wz' && [ $(wc -l < particles.csv) -eq 6003 ] && grep -q '\"status\": \"completed\"' summary.json && grep -q '\"wall_time\"' summary.json"
  WORKING_DIRECTORY ${CMAKE_BINARY_DIR}/cli_out/test1)
set_tests_properties(cli:simulate_outputs PROPERTIES LABELS integration DEPENDS cli:simulate_test1)
demcal_cli_test(simulate_geometry_csv 0 "completed"
  ${DEMCAL} simulate --scenario ${CMAKE_SOURCE_DIR}/examples/chung_ooi/test2_sphere_plane.json
  --out ${CMAKE_BINARY_DIR}/cli_out/test2)
add_test(NAME cli:geometry_header COMMAND bash -c "head -1 geometry_plane.csv | grep -qx 't,fx,fy,fz,tx,ty,tz'"
  WORKING_DIRECTORY ${CMAKE_BINARY_DIR}/cli_out/test2)
set_tests_properties(cli:geometry_header PROPERTIES LABELS integration DEPENDS cli:simulate_geometry_csv)

demcal_cli_test(bad_wrong_type 2 "wrong_type.json: /particles/0/radius: expected a number"
  ${DEMCAL} simulate --scenario ${BAD}/wrong_type.json --out ${CMAKE_BINARY_DIR}/cli_out/bad)
demcal_cli_test(bad_missing_key 2 "missing_key.json: /materials/0: missing required key \"density\""
  ${DEMCAL} simulate --scenario ${BAD}/missing_key.json --out ${CMAKE_BINARY_DIR}/cli_out/bad)
demcal_cli_test(bad_negative_radius 2 "/particles/0/radius: value -0.1 out of range. allowed: > 0"
  ${DEMCAL} simulate --scenario ${BAD}/negative_radius.json --out ${CMAKE_BINARY_DIR}/cli_out/bad)
demcal_cli_test(bad_restitution 2 "/interactions/0/restitution: value 1.5 out of range. allowed: \\[0, 1\\]"
  ${DEMCAL} simulate --scenario ${BAD}/restitution_above_one.json --out ${CMAKE_BINARY_DIR}/cli_out/bad)
demcal_cli_test(bad_time_step 2 "/time_step: time step 0.0001 s is .* of the Rayleigh time .* allowed <= 0.3"
  ${DEMCAL} simulate --scenario ${BAD}/time_step_too_large.json --out ${CMAKE_BINARY_DIR}/cli_out/bad)
demcal_cli_test(bad_unknown_key 2 "/durration: unknown key"
  ${DEMCAL} simulate --scenario ${BAD}/unknown_key.json --out ${CMAKE_BINARY_DIR}/cli_out/bad)
demcal_cli_test(bad_not_json 2 "not_json.json: invalid JSON"
  ${DEMCAL} simulate --scenario ${BAD}/not_json.json --out ${CMAKE_BINARY_DIR}/cli_out/bad)
demcal_cli_test(bad_missing_file 2 "nope.json: cannot open file"
  ${DEMCAL} simulate --scenario ${BAD}/nope.json --out ${CMAKE_BINARY_DIR}/cli_out/bad)
demcal_cli_test(bad_flag 2 "unknown or unexpected argument \"--scenaro\""
  ${DEMCAL} simulate --scenaro x.json)

# Rainfall of cohesive pairs, settle phase, checkpoint, then a restart that continues the run.
demcal_cli_test(settle_pairs 0 "settle: ended by kinetic_energy"
  ${DEMCAL} simulate --scenario ${CMAKE_SOURCE_DIR}/examples/beds/pairs_rainfall.json
  --out ${CMAKE_BINARY_DIR}/cli_out/rain)
demcal_cli_test(restart_pairs 0 "completed after 5000 steps, 0.2[0-9]+ s simulated"
  ${DEMCAL} simulate --scenario ${CMAKE_SOURCE_DIR}/examples/beds/pairs_rainfall.json
  --out ${CMAKE_BINARY_DIR}/cli_out/rain_restart --restart ${CMAKE_BINARY_DIR}/cli_out/rain/checkpoint.bin)
set_tests_properties(cli:restart_pairs PROPERTIES DEPENDS cli:settle_pairs)
demcal_cli_test(bad_restart 2 "not a usable checkpoint: missing DEMCALCK header"
  ${DEMCAL} simulate --scenario ${CMAKE_SOURCE_DIR}/examples/beds/pairs_rainfall.json
  --out ${CMAKE_BINARY_DIR}/cli_out/bad --restart ${CMAKE_SOURCE_DIR}/README.md)

# Engine part 2 input errors: EEPA limits and STL meshes.
demcal_cli_test(bad_eepa_lambda 2 "/interactions/0/plasticity_ratio: value 1 out of range. allowed: \\[0, 1\\)"
  ${DEMCAL} simulate --scenario ${BAD}/eepa_lambda_one.json --out ${CMAKE_BINARY_DIR}/cli_out/bad)
demcal_cli_test(bad_eepa_f0 2 "/interactions/0/pull_off_force: value 0.0001 out of range. allowed: <= 0"
  ${DEMCAL} simulate --scenario ${BAD}/eepa_positive_f0.json --out ${CMAKE_BINARY_DIR}/cli_out/bad)
demcal_cli_test(bad_stl_missing 2 "/walls/2/stl: .*no_such_blade.stl"
  ${DEMCAL} simulate --scenario ${BAD}/stl_missing.json --out ${CMAKE_BINARY_DIR}/cli_out/bad)
demcal_cli_test(bad_stl_inverted 2 "/walls/2/stl: .*cube_inverted.stl.*inverted"
  ${DEMCAL} simulate --scenario ${BAD}/stl_inverted.json --out ${CMAKE_BINARY_DIR}/cli_out/bad)
demcal_cli_test(simulate_vtk 0 "outputs in"
  ${DEMCAL} simulate --scenario ${CMAKE_SOURCE_DIR}/examples/chung_ooi/test7_spins.json
  --out ${CMAKE_BINARY_DIR}/cli_out/vtk --vtk)
add_test(NAME cli:vtk_files COMMAND bash -c
  "grep -q 'snapshot_spheres_000100.vtp' vtk/snapshot.pvd && grep -q 'NumberOfPoints=\"4\"' vtk/snapshot_spheres_000000.vtp"
  WORKING_DIRECTORY ${CMAKE_BINARY_DIR}/cli_out/vtk)
set_tests_properties(cli:vtk_files PROPERTIES LABELS integration DEPENDS cli:simulate_vtk)

# The seed workflow on the analytic simulator: PB-12 over the seven factors, linear surfaces, COBYLA.
demcal_cli_test(campaign_example 0 "verified error: 2.93 %"
  ${DEMCAL} campaigns run --config ${CMAKE_SOURCE_DIR}/examples/calibration/analytic_seed.json
  --db ${CMAKE_BINARY_DIR}/cli_out/campaign_example.sqlite)

# `demcal NAME --help` for every command, and every option of the command sources in a usage.
add_test(NAME cli:help COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/help.sh ${DEMCAL} ${CMAKE_SOURCE_DIR}/cli)
set_tests_properties(cli:help PROPERTIES LABELS integration)
