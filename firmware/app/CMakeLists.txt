# marg_app: the node application (firmware code: no heap, no exceptions, -Wconversion clean).
add_library(marg_app STATIC src/node.cpp src/node_commands.cpp src/node_cal.cpp src/calibration.cpp src/line_format.cpp)
target_include_directories(marg_app PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(marg_app PUBLIC marg_core marg_hal marg_driver_common marg_proto marg_calib PRIVATE marg_firmware_warnings)
# Firmware code: no exceptions; no RTTI except under UBSan, whose vptr check needs typeinfo.
target_compile_options(marg_app PRIVATE -fno-exceptions $<$<NOT:$<BOOL:${MARG_SANITIZE}>>:-fno-rtti>)

target_compile_definitions(marg_app PRIVATE MARG_FIRMWARE_VERSION="${PROJECT_VERSION}")

# Which AGOF core the node runs: float (Eigen; an FPU wants it) or fixed (integers only).
set(MARG_NODE_CORE "float" CACHE STRING "AGOF core of the node application: float or fixed")
set_property(CACHE MARG_NODE_CORE PROPERTY STRINGS float fixed)
if(MARG_NODE_CORE STREQUAL "fixed")
  target_compile_definitions(marg_app PUBLIC MARG_NODE_FIXED_CORE)
elseif(NOT MARG_NODE_CORE STREQUAL "float")
  message(FATAL_ERROR "MARG_NODE_CORE must be float or fixed, not '${MARG_NODE_CORE}'")
endif()

# The same application with the fixed-point core whatever MARG_NODE_CORE says: the host
# reference for the Cortex-M images without an FPU, which run the node on the fixed core.
add_library(marg_app_fixed STATIC EXCLUDE_FROM_ALL src/node.cpp src/node_commands.cpp src/node_cal.cpp src/calibration.cpp src/line_format.cpp)
target_include_directories(marg_app_fixed PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(marg_app_fixed PUBLIC marg_core marg_hal marg_driver_common marg_proto marg_calib PRIVATE marg_firmware_warnings)
target_compile_options(marg_app_fixed PRIVATE -fno-exceptions $<$<NOT:$<BOOL:${MARG_SANITIZE}>>:-fno-rtti>)
target_compile_definitions(marg_app_fixed PUBLIC MARG_NODE_FIXED_CORE PRIVATE MARG_FIRMWARE_VERSION="${PROJECT_VERSION}")
