# The node's stream to a PC (docs/protocol.md): protocol unit tests, the node's output in
# simulation, marg-recv's host side; and, labelled e2e, the whole path node-sim → socat pty
# pair (optionally through a corrupting relay) → marg-recv → CSV, and the live view in
# headless Chromium. The e2e scripts need socat and chromium (tools/deps.sh installs both).
marg_add_test(test_stream proto_test.cpp recv_test.cpp calview_test.cpp node_output_test.cpp)
target_link_libraries(test_stream PRIVATE marg_proto marg_recv_lib marg_node_rig)

# Test helpers: a relay that corrupts bytes with a fixed seed, and a CSV comparison.
add_executable(stream-relay relay.cpp)
target_link_libraries(stream-relay PRIVATE marg_warnings)
add_executable(stream-csv-compare csv_compare.cpp)
target_link_libraries(stream-csv-compare PRIVATE marg_warnings)

set(_stream_e2e_env
  NODE_SIM=$<TARGET_FILE:node-sim> MARG_RECV=$<TARGET_FILE:marg-recv>
  RELAY=$<TARGET_FILE:stream-relay> CSV_COMPARE=$<TARGET_FILE:stream-csv-compare>
  MARG_SCENARIO=$<TARGET_FILE:marg-scenario> MARG_BODY=$<TARGET_FILE:marg-body> MARG_EVAL=$<TARGET_FILE:marg-eval>
  RECORDING=${CMAKE_SOURCE_DIR}/tests/data/broad_01_first70s.csv.gz)
foreach(t pty_binary pty_text pty_corrupt tcp_two_nodes browser browser_cal serial_target node_clock body_joints
          cal_refusal)
  # stream_e2e_browser reads the DOM at a moment the page picks (calibrate now decided); two of
  # its checks race the 0.1 s grid of joint rows (the row shown against the window's end, the
  # plot's last point against the readout): 2 failures in 4 idle runs at 944e30d. Until the page
  # waits for the first row after the window, a failed run is made again (at most 3 runs).
  set(_run bash ${CMAKE_CURRENT_SOURCE_DIR}/e2e_${t}.sh)
  if(t STREQUAL "browser")
    set(_run bash ${CMAKE_CURRENT_SOURCE_DIR}/retry.sh 3 ${_run})
  endif()
  add_test(NAME stream_e2e_${t} COMMAND ${_run})
  set_tests_properties(stream_e2e_${t} PROPERTIES LABELS e2e TIMEOUT 120
    ENVIRONMENT "${_stream_e2e_env}")
endforeach()
# node-sim's clock error and link latency, and four nodes on four clocks through marg-recv and
# marg-body against the scenario's joint angles: the body slice's live path.
set_tests_properties(stream_e2e_node_clock stream_e2e_body_joints PROPERTIES LABELS "e2e;body")
# Sanitizer and Debug builds cannot hold real time at 200 Hz on a loaded host: looser time
# bounds there (the script says which).
if(MARG_SANITIZE OR CMAKE_BUILD_TYPE STREQUAL "Debug")
  set_tests_properties(stream_e2e_body_joints PROPERTIES ENVIRONMENT "${_stream_e2e_env};MARG_E2E_SLOW=1")
endif()
# The live page's calibration panel (issue 12) is also a calibration test.
set_tests_properties(stream_e2e_browser_cal stream_e2e_cal_refusal PROPERTIES LABELS "e2e;calib")
# One headless Chromium at a time: the two browser tests pace node-sim against wall time, and
# two Chromium start-ups at once on 2 cores eat their margins.
set_tests_properties(stream_e2e_browser stream_e2e_browser_cal PROPERTIES RESOURCE_LOCK chromium)
# Label `browser`: the asan test preset leaves them out (headless Chromium paced against wall
# time; the receiver's HTTP side runs under ASan in stream_e2e_cal_refusal and ble_panel).
set_property(TEST stream_e2e_browser APPEND PROPERTY LABELS browser)
set_property(TEST stream_e2e_browser_cal APPEND PROPERTY LABELS browser)

# marg-recv's clock-map options refused with the reason (exit 2), and an --aligned folder that
# cannot be made (exit 1).
set(_expect ${CMAKE_SOURCE_DIR}/tests/body/expect.cmake)
add_test(NAME recv_cli_max_gap
  COMMAND ${CMAKE_COMMAND} "-DCMD=$<TARGET_FILE:marg-recv>;--serial;/dev/null;--max-gap;0" -DRC=2
          "-DREGEX=--max-gap '0': seconds > 0" -P ${_expect})
add_test(NAME recv_cli_clock_window
  COMMAND ${CMAKE_COMMAND} "-DCMD=$<TARGET_FILE:marg-recv>;--serial;/dev/null;--clock-window;3" -DRC=2
          "-DREGEX=--clock-window '3': seconds >= 4" -P ${_expect})
add_test(NAME recv_cli_aligned_dir
  COMMAND ${CMAKE_COMMAND} "-DCMD=$<TARGET_FILE:marg-recv>;--serial;/dev/null;--aligned;/proc/no/such/dir" -DRC=1
          "-DREGEX=--aligned /proc/no/such/dir: " -P ${_expect})
# --body: a config error names file:line (exit 1), --body without --body-out (exit 2).
add_test(NAME recv_cli_body_config
  COMMAND ${CMAKE_COMMAND} "-DCMD=$<TARGET_FILE:marg-recv>;--serial;/dev/null;--body;${CMAKE_SOURCE_DIR}/tests/body/data/bad_body.json;--body-out;x.csv"
          -DRC=1 "-DREGEX=--body .*bad_body.json:7: joint \"elbow\": no segment \"forarm\"" -P ${_expect})
add_test(NAME recv_cli_body_out
  COMMAND ${CMAKE_COMMAND} "-DCMD=$<TARGET_FILE:marg-recv>;--serial;/dev/null;--body;x.json" -DRC=2
          "-DREGEX=--body and --body-out go together" -P ${_expect})
set_tests_properties(recv_cli_max_gap recv_cli_clock_window recv_cli_aligned_dir recv_cli_body_config recv_cli_body_out
                     PROPERTIES LABELS "body")
