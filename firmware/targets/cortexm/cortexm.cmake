# The Cortex-M build (the `arm` preset; included by the top-level CMakeLists.txt when cross-
# compiling, in place of every host area). Firmware code only: the cores, drivers and node
# application, the chip models the QEMU images need, hal/cortexm and the target mains.
#
# One build tree, several cores: each CPU gets its own copy of the firmware libraries,
# compiled from the same source files the host libraries use (globbed from their folders):
#   m4f  Cortex-M4F, hard float (fpv4-sp-d16): mps2-an386 and the STM32F411 Black Pill
#   m3   Cortex-M3, no FPU (soft float):       mps2-an385   (node on the fixed-point core)
#   m0   Cortex-M0, soft float:                 microbit     (node on the fixed-point core)
# Images: marg-an386.elf, marg-an385.elf, marg-microbit.elf (QEMU), marg-blackpill.elf/.bin/.hex.
# Each link writes a map, checks that no malloc/free/sbrk-user is in the image
# (check_image.cmake) and prints arm-none-eabi-size.
find_package(Eigen3 3.4 REQUIRED NO_MODULE)

set(MARG_ROOT ${CMAKE_SOURCE_DIR})
set(MARG_CM_DIR ${MARG_ROOT}/firmware/targets/cortexm)
set(MARG_HALCM_DIR ${MARG_ROOT}/hal/cortexm)

# Common flags. -ffp-contract=off: GCC would otherwise fuse a*b+c into VFMA on the M4F (it
# is allowed to in C++ by default), which the x86-64 host build (no FMA in its baseline ISA)
# never does; off keeps the float core's arithmetic the host's operation for operation.
set(MARG_CM_FP_CONTRACT off CACHE STRING "-ffp-contract= for the Cortex-M images (off: the host's arithmetic)")
set(MARG_CM_COMMON_FLAGS
  -ffunction-sections -fdata-sections -fno-exceptions -fno-rtti -fno-threadsafe-statics
  -fno-unwind-tables -fno-asynchronous-unwind-tables -ffp-contract=${MARG_CM_FP_CONTRACT} -fno-math-errno
  -DEIGEN_NO_MALLOC -DEIGEN_NO_IO -DMARG_CORTEXM=1 -DMARG_FIRMWARE_VERSION=\"${PROJECT_VERSION}\")
set(MARG_CM_CPU_m4f -mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 -mfloat-abi=hard)
set(MARG_CM_CPU_m3 -mcpu=cortex-m3 -mthumb -mfloat-abi=soft)
set(MARG_CM_CPU_m0 -mcpu=cortex-m0 -mthumb -mfloat-abi=soft)

# The fixed-point core, when it is there and compiles (firmware/core/src/agof_fixed.cpp).
if(EXISTS ${MARG_ROOT}/firmware/core/src/agof_fixed.cpp AND EXISTS ${MARG_ROOT}/firmware/core/include/marg/agof_fixed.hpp)
  set(MARG_CM_FIXED 1)
else()
  set(MARG_CM_FIXED 0)
endif()

file(GLOB MARG_CM_CORE_SRC CONFIGURE_DEPENDS ${MARG_ROOT}/firmware/core/src/*.cpp)
# No image runs the KF or FQA baselines (the bench compares AGOF with gda-xio): they are not
# compiled for the targets (kf.cpp is the slowest file of the core to compile).
list(REMOVE_ITEM MARG_CM_CORE_SRC ${MARG_ROOT}/firmware/core/src/kf.cpp ${MARG_ROOT}/firmware/core/src/fqa.cpp)
file(GLOB MARG_CM_APP_SRC CONFIGURE_DEPENDS ${MARG_ROOT}/firmware/app/src/*.cpp ${MARG_ROOT}/firmware/calib/src/*.cpp
  ${MARG_ROOT}/firmware/proto/src/*.cpp)
file(GLOB MARG_CM_DRV_SRC CONFIGURE_DEPENDS ${MARG_ROOT}/drivers/*/src/*.cpp)
file(GLOB MARG_CM_DRV_INC LIST_DIRECTORIES true ${MARG_ROOT}/drivers/*/include)
# Chip models: the host's model sources and register-model base, over simstatic's clock,
# bus and fault containers (host_io.cpp, fault.cpp's parser and the replay stay host-only).
file(GLOB MARG_CM_MODEL_SRC CONFIGURE_DEPENDS ${MARG_ROOT}/sim/chips/src/lsm6dsox_model.cpp
  ${MARG_ROOT}/sim/chips/src/lis3mdl_model.cpp)
set(MARG_CM_SIMBUS_SRC ${MARG_ROOT}/sim/bus/src/register_model.cpp ${MARG_CM_DIR}/simstatic/src/sim_static.cpp)

set(MARG_CM_FW_INC
  ${MARG_ROOT}/hal/include ${MARG_HALCM_DIR}/include ${MARG_ROOT}/firmware/core/include
  ${MARG_ROOT}/firmware/app/include ${MARG_ROOT}/firmware/calib/include ${MARG_ROOT}/firmware/proto/include ${MARG_CM_DRV_INC}
  ${MARG_CM_DIR}/include)
# The host's sim headers serve the MCU too: MARG_SIM_STATIC (below) selects their fixed-capacity
# containers; simstatic/src has the target's implementation of the clock and the bus.
set(MARG_CM_SIM_INC ${MARG_ROOT}/sim/bus/include ${MARG_ROOT}/sim/chips/include)

function(marg_cm_flags target cpu)
  target_compile_options(${target} PRIVATE ${MARG_CM_CPU_${cpu}} ${MARG_CM_COMMON_FLAGS})
  target_link_libraries(${target} PRIVATE Eigen3::Eigen)
endfunction()

# Optimisation of the filter cores' own files (firmware/core/src: both AGOF cores, the hard-iron
# estimate and the gda-xio baseline alike), after the build type's -O2 (empty: -O2 as the rest).
# -O3 there unrolls the cores' fixed-count loops and inlines their small helpers: fewer
# instructions per update for both AGOF cores, the same for gda-xio, at the cost of flash
# (measured in docs/session-notes/s7-cost.md; docs/cortexm-bench.md has the image sizes).
# No -ffast-math: -O3 keeps IEEE semantics (the float core stays bit-identical to the host's,
# checked by the qemu tests).
set(MARG_CM_CORE_OPT "-O3" CACHE STRING "extra -O flag for firmware/core/src on the Cortex-M images")
if(MARG_CM_CORE_OPT)
  set_source_files_properties(${MARG_CM_CORE_SRC} PROPERTIES COMPILE_OPTIONS "${MARG_CM_CORE_OPT}")
endif()

foreach(cpu m4f m3 m0)
  # Firmware libraries (the code the board runs): warnings as on the host's firmware code.
  set(fw_src ${MARG_CM_CORE_SRC} ${MARG_CM_APP_SRC} ${MARG_CM_DRV_SRC} ${MARG_HALCM_DIR}/src/cycles.cpp)
  if(NOT MARG_CM_FIXED)
    list(FILTER fw_src EXCLUDE REGEX "agof_fixed\\.cpp$")
  endif()
  add_library(marg_cm_fw_${cpu} STATIC EXCLUDE_FROM_ALL ${fw_src})
  target_include_directories(marg_cm_fw_${cpu} PUBLIC ${MARG_CM_FW_INC})
  target_link_libraries(marg_cm_fw_${cpu} PRIVATE marg_firmware_warnings)
  marg_cm_flags(marg_cm_fw_${cpu} ${cpu})
  # Without an FPU the node runs the fixed-point core (app/node_filter.hpp).
  if(MARG_CM_FIXED AND NOT cpu STREQUAL "m4f")
    target_compile_definitions(marg_cm_fw_${cpu} PUBLIC MARG_NODE_FIXED_CORE)
  endif()
  # A calibration fit runs a slice of this many units per node step (app::NodeConfig::
  # fit_units_per_step), so that a slice plus the node's own step stays within one sample
  # period at 208 Hz: true on the M4F; on the M0 the magnetometer fit's largest items alone
  # exceed what is left of a period (docs/cortexm-bench.md measures the largest step while it
  # runs); a smaller budget cannot split an item (a call does at least one), it only makes the
  # fit take more steps.
  if(cpu STREQUAL "m0")
    target_compile_definitions(marg_cm_fw_${cpu} PUBLIC MARG_NODE_FIT_UNITS=150u)
  else()
    target_compile_definitions(marg_cm_fw_${cpu} PUBLIC MARG_NODE_FIT_UNITS=2000u)
  endif()
  # Chip models and the semihosting reader (QEMU images only).
  add_library(marg_cm_sim_${cpu} STATIC EXCLUDE_FROM_ALL ${MARG_CM_MODEL_SRC} ${MARG_CM_SIMBUS_SRC}
    ${MARG_HALCM_DIR}/src/semihost.cpp ${MARG_CM_DIR}/qemu/bin_replay.cpp)
  target_include_directories(marg_cm_sim_${cpu} PUBLIC ${MARG_CM_SIM_INC} ${MARG_CM_FW_INC})
  target_link_libraries(marg_cm_sim_${cpu} PRIVATE marg_warnings)
  # The models' FIFO stores (3.5 KiB LSM6DSOX, 4 KiB ICM-20948) do not fit the micro:bit's RAM;
  # the images read one sample per edge and never enable a FIFO.
  target_compile_definitions(marg_cm_sim_${cpu} PUBLIC MARG_SIM_NO_FIFO MARG_SIM_STATIC MARG_SIM_MAX_SOURCES=6)
  marg_cm_flags(marg_cm_sim_${cpu} ${cpu})
endforeach()

# marg_cm_image(NAME CPU LDSCRIPT SOURCES... [LIBS ...]): an .elf with map, malloc check, size.
function(marg_cm_image name cpu ldscript)
  cmake_parse_arguments(I "" "" "SOURCES;LIBS" ${ARGN})
  # Start-up and runtime stubs as objects, not from a library: nothing references the vector
  # table by name, so an archive member holding it would not be linked.
  add_executable(${name} ${I_SOURCES} ${MARG_HALCM_DIR}/src/startup.cpp ${MARG_HALCM_DIR}/src/syscalls.cpp)
  set_target_properties(${name} PROPERTIES SUFFIX ".elf")
  target_link_libraries(${name} PRIVATE ${I_LIBS} marg_cm_fw_${cpu} marg_warnings)
  marg_cm_flags(${name} ${cpu})
  target_compile_definitions(${name} PRIVATE MARG_CM_FIXED=${MARG_CM_FIXED})
  target_link_options(${name} PRIVATE ${MARG_CM_CPU_${cpu}} -nostartfiles -specs=nano.specs
    -Wl,--gc-sections -Wl,-L${MARG_HALCM_DIR}/ld -Wl,-T${ldscript}
    -Wl,-Map=$<TARGET_FILE_DIR:${name}>/${name}.map -Wl,--print-memory-usage)
  set_target_properties(${name} PROPERTIES LINK_DEPENDS "${MARG_HALCM_DIR}/ld/${ldscript};${MARG_HALCM_DIR}/ld/common.ld")
  add_custom_command(TARGET ${name} POST_BUILD
    COMMAND ${CMAKE_COMMAND} -DELF=$<TARGET_FILE:${name}> -DNM=arm-none-eabi-nm
      -DSIZE=${CMAKE_SIZE} -P ${MARG_CM_DIR}/check_image.cmake
    VERBATIM)
endfunction()

# QEMU images: the node over chip models, the cores, the benchmark.
set(MARG_CM_QEMU_MAIN ${MARG_CM_DIR}/qemu/main_qemu.cpp)
marg_cm_image(marg-an386 m4f mps2-an386.ld
  SOURCES ${MARG_CM_QEMU_MAIN} ${MARG_HALCM_DIR}/qemu/mps2.cpp LIBS marg_cm_sim_m4f)
marg_cm_image(marg-an385 m3 mps2-an386.ld
  SOURCES ${MARG_CM_QEMU_MAIN} ${MARG_HALCM_DIR}/qemu/mps2.cpp LIBS marg_cm_sim_m3)
marg_cm_image(marg-microbit m0 microbit.ld
  SOURCES ${MARG_CM_QEMU_MAIN} ${MARG_HALCM_DIR}/qemu/microbit.cpp LIBS marg_cm_sim_m0)

# The board: STM32F411 Black Pill (hal/cortexm/stm32f411), .elf + .bin + .hex.
if(EXISTS ${MARG_CM_DIR}/blackpill/main_blackpill.cpp)
  file(GLOB MARG_CM_F411_SRC CONFIGURE_DEPENDS ${MARG_HALCM_DIR}/stm32f411/*.cpp)
  marg_cm_image(marg-blackpill m4f stm32f411.ld
    SOURCES ${MARG_CM_DIR}/blackpill/main_blackpill.cpp ${MARG_CM_F411_SRC})
  target_include_directories(marg-blackpill PRIVATE ${MARG_HALCM_DIR}/stm32f411)
  # Board code is firmware code: the host's firmware warning set (-Wconversion and friends).
  set_source_files_properties(${MARG_CM_DIR}/blackpill/main_blackpill.cpp ${MARG_CM_F411_SRC}
    ${MARG_HALCM_DIR}/src/startup.cpp ${MARG_HALCM_DIR}/src/syscalls.cpp ${MARG_HALCM_DIR}/src/cycles.cpp
    ${MARG_HALCM_DIR}/src/semihost.cpp ${MARG_HALCM_DIR}/qemu/mps2.cpp ${MARG_HALCM_DIR}/qemu/microbit.cpp
    PROPERTIES COMPILE_OPTIONS "-Wconversion;-Wsign-conversion;-Wdouble-promotion;-Wcast-align;-Wnull-dereference")
  add_custom_command(TARGET marg-blackpill POST_BUILD
    COMMAND ${CMAKE_OBJCOPY} -O binary $<TARGET_FILE:marg-blackpill> $<TARGET_FILE_DIR:marg-blackpill>/marg-blackpill.bin
    COMMAND ${CMAKE_OBJCOPY} -O ihex $<TARGET_FILE:marg-blackpill> $<TARGET_FILE_DIR:marg-blackpill>/marg-blackpill.hex
    VERBATIM)
endif()
