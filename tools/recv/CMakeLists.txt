# marg-recv: the PC end of the node's stream (docs/protocol.md): decode, count, record CSV,
# serve the live view (web/, three.js from Debian's libjs-three). marg_recv_lib holds the
# parts the tests use; the binary decoder itself is the firmware's marg_proto.
add_library(marg_recv_lib STATIC src/stream.cpp src/receiver.cpp src/io.cpp src/http.cpp src/calview.cpp)
target_include_directories(marg_recv_lib PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(marg_recv_lib PUBLIC marg_proto marg_calib marg_body_clock PRIVATE marg_warnings)

# Bluetooth LE input (--ble): BlueZ's D-Bus API through libsystemd's sd-bus (libsystemd-dev).
pkg_check_modules(SYSTEMD REQUIRED IMPORTED_TARGET libsystemd)
add_library(marg_recv_ble STATIC src/ble.cpp)
target_include_directories(marg_recv_ble PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(marg_recv_ble PUBLIC marg_hal PRIVATE PkgConfig::SYSTEMD marg_warnings)

# --body (live joint angles): the body pipeline's live form and the page's view of it
# (BodyOutput), for the binary and test_body.
add_library(marg_recv_body STATIC src/body_out.cpp)
target_link_libraries(marg_recv_body PUBLIC marg_recv_lib marg_body_lib PRIVATE marg_warnings)
add_executable(marg-recv src/main.cpp)
target_compile_definitions(marg-recv PRIVATE MARG_RECV_WEB_DIR="${CMAKE_CURRENT_SOURCE_DIR}/web")
target_link_libraries(marg-recv PRIVATE marg_recv_lib marg_recv_ble marg_recv_body marg_warnings)
