# marg-ctl: the host end of the command channel (docs/protocol.md section 11). The codec is
# the firmware's marg_proto; the link helpers are marg-recv's.
add_library(marg_ctl_lib STATIC src/client.cpp src/send.cpp)
target_include_directories(marg_ctl_lib PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(marg_ctl_lib PUBLIC marg_proto PRIVATE marg_recv_lib marg_warnings)

add_executable(marg-ctl src/main.cpp)
target_link_libraries(marg-ctl PRIVATE marg_ctl_lib marg_warnings)
