# marg-tune: the cross-validation is reproducible (the same report twice, whatever the number
# of threads), on two copies of the bundled excerpt named as two BROAD groups.
# Sanitizer and Debug builds run the core 10-100x slower: there one grid key with two values.
if(MARG_SANITIZE OR CMAKE_BUILD_TYPE STREQUAL "Debug")
  set(tune_grid small)
else()
  set(tune_grid full)
endif()
add_test(NAME marg_tune_cv_reproducible
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cv_reproducible.sh $<TARGET_FILE:marg-tune>
                 ${CMAKE_SOURCE_DIR}/tests/data/broad_01_first70s.csv.gz ${tune_grid})
set_tests_properties(marg_tune_cv_reproducible PROPERTIES LABELS tune)
