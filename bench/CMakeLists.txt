find_package(benchmark 1.7 REQUIRED)
add_executable(bench_core bench_core.cpp)
target_link_libraries(bench_core PRIVATE fabrics::core benchmark::benchmark)
# Benchmarks (not the INTERFACE targets) may opt in to the host's instruction set.
option(FABRICS_BENCH_NATIVE "Build benchmarks with -march=native" OFF)
if(FABRICS_BENCH_NATIVE)
  target_compile_options(bench_core PRIVATE -march=native)
endif()
