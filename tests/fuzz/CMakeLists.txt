# Fuzz harnesses (docs/fuzzing.md), one per parser of outside input, each with its seed corpus
# in corpus/NAME (crash inputs found are kept there as regressions).
# - In the clang `fuzz` build (MARG_FUZZ=ON) each is a libFuzzer binary (ASan + UBSan); ctest
#   (label fuzz) replays its corpus and runs a fixed number of fuzzing iterations from it.
# - In every other build each is linked with replay_main.cpp and ctest (label fuzz) replays
#   its corpus, so GCC's release and asan builds check the regressions too.
# RUNS: libFuzzer iterations in ctest (MARG_FUZZ builds), chosen per harness so that each run
# takes a few seconds on a loaded 2-core machine; MARG_FUZZ_SCALE multiplies them all.
set(MARG_FUZZ_SCALE 1 CACHE STRING "Factor on the ctest libFuzzer iteration counts")

add_custom_target(marg_fuzzers)

function(marg_add_fuzzer name)
  cmake_parse_arguments(F "" "RUNS" "SOURCES;LIBS" ${ARGN})
  math(EXPR runs "${F_RUNS} * ${MARG_FUZZ_SCALE}")
  set(exe fuzz_${name})
  if(MARG_FUZZ)
    add_executable(${exe} ${F_SOURCES})
    target_link_options(${exe} PRIVATE -fsanitize=fuzzer)
  else()
    add_executable(${exe} ${F_SOURCES} replay_main.cpp)
  endif()
  target_link_libraries(${exe} PRIVATE ${F_LIBS} marg_warnings)
  target_include_directories(${exe} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  add_dependencies(marg_fuzzers ${exe})
  set(corpus ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name})
  if(MARG_FUZZ)
    # -runs=0 over a folder: every file in it once (the regression replay).
    add_test(NAME fuzz_${name}_replay COMMAND ${exe} -runs=0 ${corpus})
    # A bounded, deterministic run: fixed seed and iteration count; new inputs go to a scratch
    # folder in the build tree, never into the source corpus.
    set(work ${CMAKE_CURRENT_BINARY_DIR}/work/${name})
    add_test(NAME fuzz_${name}_run
      COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:${exe}> -DWORK=${work} -DCORPUS=${corpus}
              -DRUNS=${runs} -P ${CMAKE_CURRENT_SOURCE_DIR}/run_fuzzer.cmake)
    set_tests_properties(fuzz_${name}_run PROPERTIES LABELS fuzz)
  else()
    add_test(NAME fuzz_${name}_replay COMMAND ${exe} ${corpus})
  endif()
  set_tests_properties(fuzz_${name}_replay PROPERTIES LABELS fuzz)
endfunction()

marg_add_fuzzer(decoder RUNS 20000 SOURCES fuzz_decoder.cpp LIBS marg_proto)
marg_add_fuzzer(recording RUNS 2000 SOURCES fuzz_recording.cpp LIBS marg_formats)
marg_add_fuzzer(scenario_spec RUNS 300 SOURCES fuzz_scenario_spec.cpp LIBS marg_scenario)
marg_add_fuzzer(fault_spec RUNS 20000 SOURCES fuzz_fault_spec.cpp LIBS marg_sim_bus)
marg_add_fuzzer(calibration RUNS 20000 SOURCES fuzz_calibration.cpp LIBS marg_app marg_calib)
marg_add_fuzzer(command RUNS 20000 SOURCES fuzz_command.cpp LIBS marg_proto)
marg_add_fuzzer(body_config RUNS 2000 SOURCES fuzz_body_config.cpp LIBS marg_body_model)
