# Test suite: `ctest --test-dir build` (README).  Each area has its own folder; unit tests carry
# the label "unit" (run again under ASan+UBSan in CI), end-to-end runs the label "e2e".
include(GoogleTest)
# -DDVIO_TEST_LABELS=unit (CI's sanitizer tree): test programs of other labels are left out of the
# build (their targets exist, EXCLUDE_FROM_ALL, and register no tests).  Empty: all.
set(DVIO_TEST_LABELS "" CACHE STRING "Labels of the test programs to build (empty: all)")
function(dvio_add_test NAME)
  cmake_parse_arguments(ARG "" "LABEL" "SOURCES;LIBRARIES" ${ARGN})
  if(NOT ARG_LABEL)
    set(ARG_LABEL unit)
  endif()
  set(excluded OFF)
  if(DVIO_TEST_LABELS AND NOT ARG_LABEL IN_LIST DVIO_TEST_LABELS)
    set(excluded ON)
  endif()
  add_executable(${NAME} ${ARG_SOURCES})
  if(excluded)
    set_target_properties(${NAME} PROPERTIES EXCLUDE_FROM_ALL ON)
  endif()
  target_link_libraries(${NAME} PRIVATE GTest::gtest_main ${ARG_LIBRARIES} dvio_warnings)
  target_include_directories(${NAME} PRIVATE ${CMAKE_CURRENT_FUNCTION_LIST_DIR}/common)
  target_compile_definitions(${NAME} PRIVATE
    DVIO_TEST_BUILD_DIR="${CMAKE_BINARY_DIR}" DVIO_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    DVIO_BUILD_PLUGIN_DIR="${DVIO_BUILD_PLUGIN_DIR}")
  if(NOT excluded)
    gtest_discover_tests(${NAME} PROPERTIES LABELS ${ARG_LABEL} DISCOVERY_TIMEOUT 60)
  endif()
endfunction()

# Developer convenience: -DDVIO_TEST_ONLY="core;sim" builds only those test folders.
set(DVIO_TEST_ONLY "" CACHE STRING "Test folders to build (empty: all)")
file(GLOB children RELATIVE ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/*)
foreach(child ${children})
  if(DVIO_TEST_ONLY AND NOT "${child}" IN_LIST DVIO_TEST_ONLY)
    continue()
  endif()
  if(IS_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/${child} AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${child}/CMakeLists.txt)
    add_subdirectory(${child})
  endif()
endforeach()
# tests/sdk's installed-SDK programs are e2e (label set there, not through dvio_add_test); left out,
# they show as test_sdk_*_NOT_BUILT without a label, which `ctest -L unit` does not select.
if(DVIO_TEST_LABELS AND NOT "e2e" IN_LIST DVIO_TEST_LABELS)
  foreach(t test_sdk_setup test_sdk_install)
    if(TARGET ${t})
      set_target_properties(${t} PROPERTIES EXCLUDE_FROM_ALL ON)
    endif()
  endforeach()
endif()
