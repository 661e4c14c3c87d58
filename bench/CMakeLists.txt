# Benchmarks: speed targets are checked here, never by timed tests.
add_executable(demcal_bench_bed bench_bed.cpp)
target_link_libraries(demcal_bench_bed PRIVATE demcal_engine demcal_warnings)
add_executable(demcal_bench_scale bench_scale.cpp)
target_link_libraries(demcal_bench_scale PRIVATE demcal_engine demcal_warnings
  nlohmann_json::nlohmann_json)
