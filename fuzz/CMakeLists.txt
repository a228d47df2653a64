# Fuzz targets (issue 17).  With -DDVIO_FUZZ=ON (clang, libfuzzer-14-dev) they are libFuzzer
# programs that .ci/run runs for a bounded time from corpus/; in the ordinary build they replay
# corpus/ and regressions/ (every input that ever crashed or hung) under ctest.
set(DVIO_FUZZ_TARGETS csv meta config)
foreach(t IN LISTS DVIO_FUZZ_TARGETS)
  if(DVIO_FUZZ)
    add_executable(fuzz_${t} fuzz_${t}.cpp)
    target_link_options(fuzz_${t} PRIVATE -fsanitize=fuzzer)
  else()
    add_executable(fuzz_${t} fuzz_${t}.cpp replay_main.cpp)
    file(MAKE_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${t})
    add_test(NAME fuzz_regression_${t}
             COMMAND fuzz_${t} ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${t} ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${t})
    set_tests_properties(fuzz_regression_${t} PROPERTIES LABELS unit TIMEOUT 120)
  endif()
  target_link_libraries(fuzz_${t} PRIVATE dvio::core dvio_warnings)
endforeach()
