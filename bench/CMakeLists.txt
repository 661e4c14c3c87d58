# Benchmarks: speed targets are checked here, never by timed tests.
add_executable(demcal_bench_bed bench_bed.cpp)
target_link_libraries(demcal_bench_bed PRIVATE demcal_engine demcal_warnings)
