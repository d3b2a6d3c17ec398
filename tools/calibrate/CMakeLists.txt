# marg-calibrate: the node's calibration code (firmware/calib) over a recording, with a report
# and the calibration JSON (docs/calibration.md). marg_calibrate_lib also reads that JSON for
# marg-eval --calibration. nlohmann-json (Debian nlohmann-json3-dev) does the JSON.
find_package(nlohmann_json 3.10 REQUIRED)
add_library(marg_calibrate_lib STATIC src/calibrate.cpp src/calfile.cpp)
target_include_directories(marg_calibrate_lib PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(marg_calibrate_lib PUBLIC marg_calib marg_formats PRIVATE nlohmann_json::nlohmann_json marg_warnings)

add_executable(marg-calibrate main.cpp)
target_link_libraries(marg-calibrate PRIVATE marg_calibrate_lib marg_warnings)
