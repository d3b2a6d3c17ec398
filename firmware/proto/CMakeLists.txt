# marg_proto: the node's wire protocol (docs/protocol.md): frame layout, CRC-16, COBS, the
# encoder the firmware sends with and the streaming decoder the host tools and tests use.
# Firmware code: no heap, no exceptions, -Wconversion clean; the same sources build for the
# MCU and for the host.
add_library(marg_proto STATIC src/crc16.cpp src/cobs.cpp src/frame.cpp src/decoder.cpp src/command.cpp)
target_include_directories(marg_proto PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(marg_proto PUBLIC marg_hal PRIVATE marg_firmware_warnings)
target_compile_options(marg_proto PRIVATE -fno-exceptions $<$<NOT:$<BOOL:${MARG_SANITIZE}>>:-fno-rtti>)
