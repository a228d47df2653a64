# Template of a third-party dvio plugin: an AHRS/compass heading update.  Builds only through the
# installed dvio package:  cmake -S . -B build -DCMAKE_PREFIX_PATH=<dvio prefix> && cmake --build build
cmake_minimum_required(VERSION 3.18)
project(dvio_heading_plugin VERSION 1.0.0 LANGUAGES CXX)

find_package(dvio 4.0 REQUIRED)  # dvio::sdk and dvio_add_plugin(); SameMajorVersion

# dvio_heading.so in the build folder (the example config's plugin_path), installed to
# <prefix>/lib/dvio/plugins.
dvio_add_plugin(heading SOURCES heading.cpp)
target_compile_options(dvio_plugin_heading PRIVATE -Wall -Wextra -Wpedantic)

option(HEADING_BUILD_TESTS "Build the unit tests (GoogleTest)" ON)
if(HEADING_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
