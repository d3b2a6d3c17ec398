# ctest driver for one bounded libFuzzer run (tests/fuzz/CMakeLists.txt): a fresh scratch
# corpus folder first (libFuzzer writes new inputs into its first folder), the seed corpus
# second, a fixed seed and iteration count, crash files into the scratch folder.
file(REMOVE_RECURSE ${WORK})
file(MAKE_DIRECTORY ${WORK}/new ${WORK}/artifacts)
execute_process(
  COMMAND ${EXE} -seed=1 -runs=${RUNS} -max_len=4096 -timeout=10 -rss_limit_mb=1024
          -print_final_stats=1 -artifact_prefix=${WORK}/artifacts/ ${WORK}/new ${CORPUS}
  RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  file(GLOB found ${WORK}/artifacts/*)
  message(FATAL_ERROR "fuzzer failed (exit ${rc}); inputs kept: ${found}")
endif()
