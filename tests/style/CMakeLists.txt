# The size rules of core/ and sources/ (issue 25): no function over 100 lines, no core/src file over
# 500 (scripts/check-code-size.sh), and the checker's own self-test.  Label "style": no build needed.
add_test(NAME Style.CodeSizeOfCoreAndSources COMMAND ${PROJECT_SOURCE_DIR}/scripts/check-code-size.sh)
add_test(NAME Style.CodeSizeCheckerNamesWhatIsTooLong
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/check_code_size_selftest.sh ${PROJECT_SOURCE_DIR}/scripts/check-code-size.sh)
set_tests_properties(Style.CodeSizeOfCoreAndSources Style.CodeSizeCheckerNamesWhatIsTooLong PROPERTIES LABELS style)
