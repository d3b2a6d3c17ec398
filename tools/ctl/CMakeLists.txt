# marg-ctl: the host end of the command channel (docs/protocol.md section 11). The codec is
# the firmware's marg_proto; the link helpers are marg-recv's.
# --send reads the calibration JSON with nlohmann-json, as marg-calibrate writes it.
find_package(nlohmann_json 3.10 REQUIRED)
add_library(marg_ctl_lib STATIC src/client.cpp src/send.cpp)
target_include_directories(marg_ctl_lib PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(marg_ctl_lib PUBLIC marg_proto PRIVATE marg_recv_lib nlohmann_json::nlohmann_json marg_warnings)

add_executable(marg-ctl src/main.cpp)
target_link_libraries(marg-ctl PRIVATE marg_ctl_lib marg_warnings)
