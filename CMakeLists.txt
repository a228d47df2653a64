cmake_minimum_required(VERSION 3.18)
project(dvio VERSION 4.0.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
# Anything timed is built with -O2 (docs/performance.md).  RelWithDebInfo keeps CMake's default
# (-O2 -g -DNDEBUG) as a cache entry, so that -DCMAKE_CXX_FLAGS_RELWITHDEBINFO=... takes effect
# (.ci/run's sanitizer tree: -O1 with line tables only; a normal variable here used to override it).
set(CMAKE_CXX_FLAGS_RELEASE "-O2 -DNDEBUG")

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
if(DVIO_SANITIZE AND NOT DVIO_FUZZ)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
    # GCC 12's -Wmaybe-uninitialized gives false positives on std::variant under the sanitizers.
    add_compile_options(-Wno-maybe-uninitialized)
  endif()
endif()

if(DVIO_FUZZ)
  # One clang tree for CI's sanitizer tests and its fuzzing (.ci/run): everything is built with
  # ASan + UBSan (DVIO_FUZZ implies DVIO_SANITIZE); the kernel, the recording sources and the fuzz
  # targets also get libFuzzer's coverage instrumentation (fuzzer-no-link, below), and only the fuzz
  # programs link the libFuzzer driver (fuzz/CMakeLists.txt).  The unit tests build and run here
  # too (with DVIO_BUILD_TESTS): the ASan runtime has no-op coverage callbacks for programs without
  # the driver.
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "DVIO_FUZZ=ON needs clang (CXX=clang++-14, libfuzzer-14-dev)")
  endif()
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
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
if((DVIO_SANITIZE OR DVIO_FUZZ) AND CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  # clang links its (static) ASan runtime into programs only, and a shared library's __asan_*
  # references are resolved from the program when it is loaded: the plugins are linked without
  # cmake/DvioPlugin.cmake's --no-undefined here (the ordinary build keeps that check).
  get_property(_dvio_plugins GLOBAL PROPERTY DVIO_PLUGIN_TARGETS)
  foreach(t IN LISTS _dvio_plugins)
    get_target_property(_opts ${t} LINK_OPTIONS)
    list(REMOVE_ITEM _opts "LINKER:--no-undefined")
    set_target_properties(${t} PROPERTIES LINK_OPTIONS "${_opts}")
  endforeach()
endif()
if(DVIO_FUZZ)
  # Coverage instrumentation where the fuzz targets run: the kernel and the recording sources (and
  # the targets, fuzz/CMakeLists.txt); the rest of the tree is ASan + UBSan only.
  foreach(t dvio_core dvio_sources)
    if(TARGET ${t})
      target_compile_options(${t} PRIVATE -fsanitize=fuzzer-no-link)
    endif()
  endforeach()
endif()
if(DVIO_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
  dvio_subdir(bench)
endif()
