# Fuzz targets (issue 17).  With -DDVIO_FUZZ=ON (clang, libfuzzer-14-dev) they are libFuzzer
# programs that .ci/run runs for a bounded time from corpus/; in the ordinary build they replay
# corpus/ and regressions/ (every input that ever crashed or hung) under ctest, and so does
# libFuzzer in a DVIO_FUZZ tree with tests.
# csv, meta, config: the kernel's readers; bag, json, bag_container: the recording sources
# (sources/, dvio_sources; bag: messages on a well-formed container, bag_container: the container).
set(DVIO_FUZZ_TARGETS csv meta config)
if(TARGET dvio_sources)
  list(APPEND DVIO_FUZZ_TARGETS bag json bag_container)
endif()
foreach(t IN LISTS DVIO_FUZZ_TARGETS)
  if(DVIO_FUZZ)
    add_executable(fuzz_${t} fuzz_${t}.cpp)
    target_compile_options(fuzz_${t} PRIVATE -fsanitize=fuzzer-no-link)
    target_link_options(fuzz_${t} PRIVATE -fsanitize=fuzzer)
    if(DVIO_BUILD_TESTS)
      # The same replay in the sanitizer tree (.ci/run: `ctest -L unit` there), by libFuzzer itself:
      # -runs=0 runs every input of the folders once and does not fuzz.
      add_test(NAME fuzz_regression_${t}
               COMMAND fuzz_${t} -runs=0 -rss_limit_mb=2048
                       ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${t} ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${t})
      set_tests_properties(fuzz_regression_${t} PROPERTIES LABELS unit TIMEOUT 120)
    endif()
  else()
    add_executable(fuzz_${t} fuzz_${t}.cpp replay_main.cpp)
    file(MAKE_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${t})
    add_test(NAME fuzz_regression_${t}
             COMMAND fuzz_${t} ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${t} ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${t})
    set_tests_properties(fuzz_regression_${t} PROPERTIES LABELS unit TIMEOUT 120)
  endif()
  target_link_libraries(fuzz_${t} PRIVATE dvio::core dvio_warnings)
endforeach()
# fuzz_meta: meta.yaml is read by the dataset folder source (sources/src/meta.cpp).
foreach(t meta bag json bag_container)
  if(TARGET fuzz_${t})
    target_link_libraries(fuzz_${t} PRIVATE dvio_sources)
  endif()
endforeach()
# fuzz_bag_seed IN.bag OUT: a bag's messages in fuzz_bag's input form (how corpus/bag/ was made).
if(TARGET dvio_sources AND NOT DVIO_FUZZ)
  find_package(RosbagStorage REQUIRED)
  add_executable(fuzz_bag_seed fuzz_bag_seed.cpp)
  target_link_libraries(fuzz_bag_seed PRIVATE RosbagStorage::RosbagStorage dvio_warnings)
  get_target_property(_rbs_inc RosbagStorage::RosbagStorage INTERFACE_INCLUDE_DIRECTORIES)
  target_include_directories(fuzz_bag_seed SYSTEM PRIVATE ${_rbs_inc})
endif()
