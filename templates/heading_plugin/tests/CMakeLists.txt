# Unit tests of the measurement model (heading_model.hpp): the Jacobian against central
# differences, the angle wrap, the reader's values and its file/line errors.
find_package(GTest REQUIRED)
include(GoogleTest)
add_executable(test_heading_model test_heading_model.cpp)
target_include_directories(test_heading_model PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(test_heading_model PRIVATE dvio::sdk GTest::gtest_main)
target_compile_options(test_heading_model PRIVATE -Wall -Wextra -Wpedantic)
gtest_discover_tests(test_heading_model DISCOVERY_TIMEOUT 60)
