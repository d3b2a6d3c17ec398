# The Cortex-M images under QEMU (label `qemu`), when arm-none-eabi-g++ and qemu-system-arm
# are installed (tools/deps.sh installs both). The fixture test qemu.build_images configures
# and builds the `arm` preset (toolchain/arm-none-eabi.cmake) into MARG_ARM_BUILD_DIR; the
# other tests run the images with semihosting and compare with marg-qemu-ref, which runs the
# same thing on the host (node-sim's rig, the cores) over the same binary recording.
# Not in the sanitizer build: its test preset leaves out the label `qemu` (the images are the
# release stage's), so the host references would be built for nothing.
if(MARG_SANITIZE)
  return()
endif()
add_executable(marg-qemu-ref qemu_ref.cpp)
target_include_directories(marg-qemu-ref PRIVATE ${CMAKE_SOURCE_DIR}/firmware/targets/cortexm/include)
target_link_libraries(marg-qemu-ref PRIVATE marg_node_rig marg_core marg_formats marg_warnings)
# The float core with scalar Eigen (the Cortex-M's arithmetic): see qemu_ref_novec.cpp.
# The same reference over the fixed-core node (the images without an FPU run that node).
add_executable(marg-qemu-ref-fixed qemu_ref.cpp)
target_include_directories(marg-qemu-ref-fixed PRIVATE ${CMAKE_SOURCE_DIR}/firmware/targets/cortexm/include)
target_link_libraries(marg-qemu-ref-fixed PRIVATE marg_node_rig_fixed marg_core marg_formats marg_warnings)
add_executable(marg-qemu-ref-novec qemu_ref_novec.cpp ${CMAKE_SOURCE_DIR}/firmware/core/src/agof.cpp
  ${CMAKE_SOURCE_DIR}/firmware/core/src/agof_default.cpp ${CMAKE_SOURCE_DIR}/firmware/core/src/mag_offset.cpp)
target_include_directories(marg-qemu-ref-novec PRIVATE ${CMAKE_SOURCE_DIR}/firmware/targets/cortexm/include
  ${CMAKE_SOURCE_DIR}/firmware/core/include)
target_compile_definitions(marg-qemu-ref-novec PRIVATE EIGEN_DONT_VECTORIZE)
target_compile_options(marg-qemu-ref-novec PRIVATE -ffp-contract=off)
target_link_libraries(marg-qemu-ref-novec PRIVATE Eigen3::Eigen marg_warnings)

find_program(MARG_ARM_CXX arm-none-eabi-g++)
find_program(MARG_QEMU_ARM qemu-system-arm)
if(NOT MARG_ARM_CXX OR NOT MARG_QEMU_ARM)
  message(STATUS "QEMU tests off: arm-none-eabi-g++ or qemu-system-arm not found (tools/deps.sh)")
  return()
endif()

set(MARG_ARM_BUILD_DIR ${CMAKE_SOURCE_DIR}/build/arm CACHE PATH
    "Build tree of the `arm` preset that the QEMU tests build and run (shared by the host presets)")
set(run ${CMAKE_CURRENT_SOURCE_DIR}/run-case.sh)
set(work ${CMAKE_CURRENT_BINARY_DIR}/work)
set(env MARG_QEMU_REF=$<TARGET_FILE:marg-qemu-ref> MARG_QEMU_REF_FIXED=$<TARGET_FILE:marg-qemu-ref-fixed> MARG_QEMU_REF_NOVEC=$<TARGET_FILE:marg-qemu-ref-novec>
    MARG_ARM_BUILD_DIR=${MARG_ARM_BUILD_DIR}
    MARG_QEMU_WORK=${work} MARG_TEST_DATA=${CMAKE_SOURCE_DIR}/tests/data MARG_SOURCE_DIR=${CMAKE_SOURCE_DIR})

add_test(NAME qemu.build_images COMMAND ${run} build)
set_tests_properties(qemu.build_images PROPERTIES FIXTURES_SETUP qemu_images TIMEOUT 1200 RUN_SERIAL TRUE)
add_test(NAME qemu.prepare_recordings COMMAND ${run} prepare)
set_tests_properties(qemu.prepare_recordings PROPERTIES FIXTURES_SETUP qemu_data TIMEOUT 120)

foreach(case
    an386.node_float_vs_host an386.float_core_vs_host an386.float_core_bitexact_scalar
    an386.fixed_core_bitexact an386.fault_bus_error
    microbit.fixed_core_bitexact microbit.float_core_bitexact_scalar microbit.node_fixed_vs_host
    microbit.fault_bus_error
    an385.fixed_core_bitexact an385.float_core_bitexact_scalar an385.node_fixed_vs_host
    an386.bench_smoke m0.fixed_core_no_soft_float)
  add_test(NAME qemu.${case} COMMAND ${run} ${case})
  set_tests_properties(qemu.${case} PROPERTIES FIXTURES_REQUIRED "qemu_images;qemu_data" TIMEOUT 120)
endforeach()

# The PC receiver, when it is built: the node tests feed it the UART stream too.
if(TARGET marg-recv)
  list(APPEND env MARG_RECV=$<TARGET_FILE:marg-recv>)
endif()

get_property(qemu_tests DIRECTORY PROPERTY TESTS)
set_tests_properties(${qemu_tests} PROPERTIES LABELS qemu ENVIRONMENT "${env}")
