# marg-tune: the cross-validation is reproducible (the same report twice, whatever the number
# of threads), on two copies of the bundled excerpt named as two BROAD groups.
add_test(NAME marg_tune_cv_reproducible
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cv_reproducible.sh $<TARGET_FILE:marg-tune>
                 ${CMAKE_SOURCE_DIR}/tests/data/broad_01_first70s.csv.gz)
set_tests_properties(marg_tune_cv_reproducible PROPERTIES LABELS tune)
