# Benchmarks (Google Benchmark): separate executables, never run as tests.
if(MARG_BUILD_BENCH)
  find_package(benchmark REQUIRED)
  add_executable(marg-bench bench_cores.cpp bench_fixed.cpp)
  target_link_libraries(marg-bench PRIVATE marg_core benchmark::benchmark marg_warnings)

  add_executable(marg-bench-reader bench_reader.cpp)
  target_link_libraries(marg-bench-reader PRIVATE marg_formats benchmark::benchmark marg_warnings)
  target_compile_definitions(marg-bench-reader PRIVATE MARG_TEST_DATA_DIR="${CMAKE_SOURCE_DIR}/tests/data")
endif()
