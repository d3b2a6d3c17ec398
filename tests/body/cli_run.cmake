# The three commands of docs/body.md in a row: marg-scenario writes an upper-limb-reach
# capture, marg-body turns it into joint angles and .sto files, marg-eval --joints scores them.
execute_process(COMMAND ${SCENARIO} --name upper-limb-reach --seed 2 --duration ${MOTION} --rate ${RATE} --out ${OUT}
                RESULT_VARIABLE rc ERROR_VARIABLE err)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "marg-scenario failed (${rc}): ${err}")
endif()
execute_process(COMMAND ${BODY} --config ${OUT}/body.json --out ${OUT}/out
                        ${OUT}/node1.csv ${OUT}/node2.csv ${OUT}/node3.csv ${OUT}/node4.csv
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "marg-body failed (${rc}): ${err}")
endif()
message(STATUS "${out}")
# Each node's line reports the rows the filter gave no orientation for (before it initialised).
foreach(n 1 2 3 4)
  if(NOT out MATCHES "node ${n} [a-z_ ]+ samples=[0-9]+ [^\n]*filter restarts=[0-9]+, rows before init=[0-9]+ ")
    message(FATAL_ERROR "node ${n}: no 'rows before init' in marg-body's report")
  endif()
endforeach()
foreach(f joints.csv orientations.sto calibration.sto)
  if(NOT EXISTS ${OUT}/out/${f})
    message(FATAL_ERROR "marg-body did not write ${f}")
  endif()
endforeach()
execute_process(COMMAND ${EVAL} --joints ${OUT}/out/joints.csv --truth ${OUT}/truth_joints.csv
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "marg-eval --joints failed (${rc}): ${err}")
endif()
message(STATUS "${out}")
if(NOT out MATCHES "elbow_r_flexion +RMSE +[01]\\.[0-9]+ deg")
  message(FATAL_ERROR "elbow flexion RMSE not below 2 deg")
endif()
# The calibration refused: exit status 3 with the reason.
file(READ ${OUT}/body.json cfg)
string(REPLACE "\"start_s\": 1.0" "\"start_s\": 6.0" cfg "${cfg}")
file(WRITE ${OUT}/body_moving.json "${cfg}")
execute_process(COMMAND ${BODY} --config ${OUT}/body_moving.json --out ${OUT}/out2
                        ${OUT}/node1.csv ${OUT}/node2.csv ${OUT}/node3.csv ${OUT}/node4.csv
                RESULT_VARIABLE rc ERROR_VARIABLE err)
if(NOT rc EQUAL 3 OR NOT err MATCHES "not still in the pose window")
  message(FATAL_ERROR "a moving pose was not refused with status 3: ${rc} ${err}")
endif()
