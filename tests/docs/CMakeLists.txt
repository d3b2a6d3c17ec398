# Docs that quote generated figures: the README's accuracy table against docs/results.md.
add_test(NAME docs.readme_quotes_results COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/readme_figures.sh ${CMAKE_SOURCE_DIR})
