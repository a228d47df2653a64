# Test suite: `ctest --test-dir build` (README).  Each area has its own folder; unit tests carry
# the label "unit" (run again under ASan+UBSan in CI), end-to-end runs the label "e2e".
include(GoogleTest)
function(dvio_add_test NAME)
  cmake_parse_arguments(ARG "" "LABEL" "SOURCES;LIBRARIES" ${ARGN})
  if(NOT ARG_LABEL)
    set(ARG_LABEL unit)
  endif()
  add_executable(${NAME} ${ARG_SOURCES})
  target_link_libraries(${NAME} PRIVATE GTest::gtest_main ${ARG_LIBRARIES} dvio_warnings)
  target_include_directories(${NAME} PRIVATE ${CMAKE_CURRENT_FUNCTION_LIST_DIR}/common)
  target_compile_definitions(${NAME} PRIVATE
    DVIO_TEST_BUILD_DIR="${CMAKE_BINARY_DIR}" DVIO_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    DVIO_BUILD_PLUGIN_DIR="${DVIO_BUILD_PLUGIN_DIR}")
  gtest_discover_tests(${NAME} PROPERTIES LABELS ${ARG_LABEL} DISCOVERY_TIMEOUT 60)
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
