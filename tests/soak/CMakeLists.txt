# The soak (firmware/targets/sim/soak.cpp) for 10 simulated minutes at 1 kHz, with a fault
# every 30 s on average (the 24 h version is tools/soak). Deterministic: fixed seed; its checks
# count and compare, none of them is timed.
# Release builds only: under ASan + UBSan the two runs take minutes, beyond the test budget.
if(MARG_SANITIZE)
  return()
endif()
add_test(NAME soak_10min COMMAND marg-soak --minutes 10 --fault-every 30 --clean 120 --report 60 --seed 1)
set_tests_properties(soak_10min PROPERTIES LABELS soak)
