cmake_minimum_required(VERSION 3.18)
project(dvio VERSION 2.0.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
# Anything timed is built with -O2 (docs/performance.md).
set(CMAKE_CXX_FLAGS_RELEASE "-O2 -DNDEBUG")
set(CMAKE_CXX_FLAGS_RELWITHDEBINFO "-O2 -g -DNDEBUG")

option(DVIO_WERROR "Treat compiler warnings as errors (CI)" OFF)
option(DVIO_SANITIZE "Build with AddressSanitizer + UndefinedBehaviorSanitizer" OFF)
option(DVIO_BUILD_TESTS "Build the test suite" ON)
option(DVIO_BUILD_BENCHMARKS "Build the Google Benchmark programs" ON)
option(DVIO_FUZZ "Build fuzz/ as libFuzzer targets (clang; docs/reliability.md)" OFF)

include(GNUInstallDirs)
list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)

# ---- dependencies (all Debian 12 packages; scripts/install-deps.sh)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
# The same component list goes into the installed package's find_dependency (cmake/dvioConfig.cmake.in).
set(DVIO_OPENCV_COMPONENTS core imgproc imgcodecs video features2d calib3d)
find_package(OpenCV 4 REQUIRED COMPONENTS ${DVIO_OPENCV_COMPONENTS})
find_package(yaml-cpp 0.7 REQUIRED)
if(NOT TARGET yaml-cpp::yaml-cpp)
  add_library(yaml-cpp::yaml-cpp INTERFACE IMPORTED)
  target_link_libraries(yaml-cpp::yaml-cpp INTERFACE yaml-cpp)
endif()
# Debian ships no boost_dll config: Boost.DLL and Boost.Math are header-only here.
find_package(Boost 1.74 REQUIRED)
find_package(fmt REQUIRED)
find_package(CLI11 REQUIRED)
find_package(Threads REQUIRED)

# ---- common compile options for our own targets
add_library(dvio_warnings INTERFACE)
target_compile_options(dvio_warnings INTERFACE -Wall -Wextra -Wpedantic -Wno-deprecated-copy)
if(DVIO_WERROR)
  target_compile_options(dvio_warnings INTERFACE -Werror)
endif()
if(DVIO_SANITIZE)
  # GCC 12's -Wmaybe-uninitialized gives false positives on std::variant under the sanitizers.
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined
                      -Wno-maybe-uninitialized)
  add_link_options(-fsanitize=address,undefined)
endif()

if(DVIO_FUZZ)
  # Coverage instrumentation everywhere, the libFuzzer driver only in the fuzz programs.
  add_compile_options(-fsanitize=address,undefined,fuzzer-no-link -fno-omit-frame-pointer
                      -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

# Build-tree layout: plugins land in one folder the host searches.
set(DVIO_BUILD_PLUGIN_DIR ${CMAKE_BINARY_DIR}/plugins)
set(DVIO_INSTALL_PLUGIN_DIR ${CMAKE_INSTALL_LIBDIR}/dvio/plugins)

# Developer convenience: -DDVIO_SKIP_DIRS="apps;bench" leaves folders out of the build.
set(DVIO_SKIP_DIRS "" CACHE STRING "Top-level folders to leave out (development only)")
macro(dvio_subdir dir)
  if(NOT "${dir}" IN_LIST DVIO_SKIP_DIRS)
    add_subdirectory(${dir})
  endif()
endmacro()

add_subdirectory(core)
include(DvioPlugin)
dvio_subdir(sim)
dvio_subdir(eval)
dvio_subdir(plugins)
dvio_subdir(sources)
dvio_subdir(apps)
# `cmake --install`: configs and the CMake package (find_package(dvio) -> dvio::sdk, dvio_add_plugin).
include(DvioPackage)

if(DVIO_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  dvio_subdir(tests)
endif()
if(DVIO_BUILD_TESTS OR DVIO_FUZZ)
  dvio_subdir(fuzz)
endif()
if(DVIO_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
  dvio_subdir(bench)
endif()
