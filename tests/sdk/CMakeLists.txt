# The installed SDK end to end (label e2e): `cmake --install` into a prefix under this folder, the
# plugin template built against it through find_package(dvio) in its own CMake project (with its
# unit tests), a package probe project, and `dvio run` case 6 with and without the template's
# heading update on a simulated dataset that carries heading.csv.
#
# test_sdk_setup (FIXTURES_SETUP dvio_sdk) installs, builds and simulates once; every test of
# test_sdk_install requires that fixture, so `ctest -R Sdk` runs the setup first.
set(DVIO_SDK_WORK_DIR ${CMAKE_CURRENT_BINARY_DIR}/work)
get_property(dvio_plugin_targets GLOBAL PROPERTY DVIO_PLUGIN_TARGETS)

foreach(name test_sdk_setup test_sdk_install)
  add_executable(${name} ${name}.cpp sdk_test_util.hpp)
  target_link_libraries(${name} PRIVATE GTest::gtest_main dvio_core dvio_warnings)
  target_compile_definitions(${name} PRIVATE
    DVIO_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    DVIO_TEST_BUILD_DIR="${CMAKE_BINARY_DIR}"
    DVIO_SDK_WORK_DIR="${DVIO_SDK_WORK_DIR}"
    DVIO_CMAKE_COMMAND="${CMAKE_COMMAND}"
    DVIO_CTEST_COMMAND="${CMAKE_CTEST_COMMAND}"
    DVIO_CMAKE_GENERATOR="${CMAKE_GENERATOR}"
    DVIO_CXX_COMPILER="${CMAKE_CXX_COMPILER}"
    DVIO_CXX_LAUNCHER="${CMAKE_CXX_COMPILER_LAUNCHER}"
    DVIO_INSTALL_LIBDIR="${CMAKE_INSTALL_LIBDIR}"
    DVIO_PROJECT_VERSION="${PROJECT_VERSION}"
    DVIO_SOVERSION="${PROJECT_VERSION_MAJOR}")
endforeach()
# `cmake --install` copies every installable target: they must all be built first.
if(TARGET dvio)
  add_dependencies(test_sdk_setup dvio)
endif()
if(dvio_plugin_targets)
  add_dependencies(test_sdk_setup ${dvio_plugin_targets})
endif()

gtest_discover_tests(test_sdk_setup DISCOVERY_TIMEOUT 60
  PROPERTIES LABELS e2e FIXTURES_SETUP dvio_sdk TIMEOUT 600)
gtest_discover_tests(test_sdk_install DISCOVERY_TIMEOUT 60
  PROPERTIES LABELS e2e FIXTURES_REQUIRED dvio_sdk TIMEOUT 300)

# The template's model tests also run in the main suite (label unit, so also under ASan + UBSan),
# compiled from the template's own source.
dvio_add_test(test_sdk_heading_model
  SOURCES ${PROJECT_SOURCE_DIR}/templates/heading_plugin/tests/test_heading_model.cpp
  LIBRARIES dvio::sdk)
target_include_directories(test_sdk_heading_model PRIVATE ${PROJECT_SOURCE_DIR}/templates/heading_plugin)

# The SDK's shared geometry parameters (dvio/param_geometry.hpp), header-only.
dvio_add_test(test_sdk_param_geometry SOURCES test_param_geometry.cpp LIBRARIES dvio::sdk)

# The SDK camera models (dvio/camera_model.hpp) against OpenCV's projections and numeric differences.
dvio_add_test(test_sdk_camera_model SOURCES test_camera_model.cpp LIBRARIES dvio::sdk ${OpenCV_LIBS})

# The SDK's test tools (dvio/testing/): numeric Jacobian, Linearization, the production test kernel.
if(TARGET dvio_core)
  dvio_add_test(test_sdk_testing_tools SOURCES test_testing_tools.cpp LIBRARIES dvio_core)
endif()
dvio_add_test(test_sdk_gap_detector SOURCES test_gap_detector.cpp LIBRARIES dvio::sdk)
