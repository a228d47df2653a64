# Package probe (tests/sdk): what find_package(dvio) gives a consumer.  Prints "probe: key=value"
# lines that test_sdk_install checks, and builds a host program against dvio::core.
cmake_minimum_required(VERSION 3.18)
project(dvio_package_probe LANGUAGES CXX)

# SameMajorVersion: a request for another major version is refused (quietly here; checked below).
find_package(dvio ${PROBE_OTHER_MAJOR} QUIET)
message(STATUS "probe: other_major_found=${dvio_FOUND}")
unset(dvio_FOUND)

find_package(dvio ${PROBE_VERSION} REQUIRED)
message(STATUS "probe: version=${dvio_VERSION}")
message(STATUS "probe: abi=${dvio_SDK_ABI_MAJOR}")
foreach(prop INTERFACE_INCLUDE_DIRECTORIES INTERFACE_COMPILE_DEFINITIONS INTERFACE_LINK_LIBRARIES)
  get_target_property(value dvio::sdk ${prop})
  message(STATUS "probe: sdk.${prop}=${value}")
endforeach()
if(COMMAND dvio_add_plugin)
  message(STATUS "probe: dvio_add_plugin=defined")
endif()

add_executable(probe_host probe_host.cpp)
target_link_libraries(probe_host PRIVATE dvio::core)
