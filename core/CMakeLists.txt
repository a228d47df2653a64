# dvio::sdk — the public plugin SDK (header-only): everything a plugin may include.
add_library(dvio_sdk INTERFACE)
add_library(dvio::sdk ALIAS dvio_sdk)
target_include_directories(dvio_sdk INTERFACE
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_compile_features(dvio_sdk INTERFACE cxx_std_17)
# Host and plugins must agree on Boost.DLL's path type (docs: NOTES on Boost 1.74).
target_compile_definitions(dvio_sdk INTERFACE BOOST_DLL_USE_STD_FS)
target_link_libraries(dvio_sdk INTERFACE Eigen3::Eigen Boost::headers opencv_core ${CMAKE_DL_LIBS})
set_target_properties(dvio_sdk PROPERTIES EXPORT_NAME sdk)

# dvio_core — the filter kernel, config system, plugin loader and dataset I/O (host side).
file(GLOB DVIO_CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(dvio_core SHARED ${DVIO_CORE_SOURCES})
add_library(dvio::core ALIAS dvio_core)
target_include_directories(dvio_core PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/runtime/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(dvio_core PUBLIC dvio::sdk fmt::fmt yaml-cpp::yaml-cpp ${OpenCV_LIBS} Threads::Threads
                                PRIVATE dvio_warnings)
target_compile_definitions(dvio_core PRIVATE
  DVIO_BUILD_PLUGIN_DIR="${DVIO_BUILD_PLUGIN_DIR}"
  DVIO_INSTALL_PLUGIN_DIR="${DVIO_INSTALL_PLUGIN_DIR}"
  DVIO_INSTALL_BINDIR="${CMAKE_INSTALL_BINDIR}")
set_target_properties(dvio_core PROPERTIES VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR}
  EXPORT_NAME core)

# The package version (project(), find_package's version file) and the SDK header a plugin's ABI
# stamp comes from must agree: catch a bump of one without the other at configure time.
file(STRINGS ${CMAKE_CURRENT_SOURCE_DIR}/include/dvio/version.hpp _dvio_version_line
     REGEX "^#define DVIO_VERSION_STRING \"[0-9.]+\"")
string(REGEX REPLACE ".*\"([0-9.]+)\".*" "\\1" _dvio_header_version "${_dvio_version_line}")
if(NOT _dvio_header_version STREQUAL PROJECT_VERSION)
  message(FATAL_ERROR "core/include/dvio/version.hpp says DVIO_VERSION_STRING \"${_dvio_header_version}\" "
                      "but CMakeLists.txt says project(dvio VERSION ${PROJECT_VERSION}); make them agree.")
endif()

# The build tree's plugin folder is searched only by the build-tree copy of the library (compared by
# file identity at run time), so an installed dvio never loads a build tree's plugins; an installed
# copy also searches <its prefix>/lib/dvio/plugins, for host programs outside the prefix.
set_property(SOURCE ${CMAKE_CURRENT_SOURCE_DIR}/src/plugin_loader.cpp APPEND PROPERTY
  COMPILE_DEFINITIONS "DVIO_CORE_BUILD_FILE=\"$<TARGET_FILE:dvio_core>\"" "DVIO_INSTALL_LIBDIR=\"${CMAKE_INSTALL_LIBDIR}\"")

# ---- install: the SDK headers (everything a plugin may include), the runtime headers a host program
# linking dvio::core needs, and the library; the package itself is written by cmake/DvioPackage.cmake.
install(DIRECTORY include/dvio DESTINATION ${CMAKE_INSTALL_INCLUDEDIR} FILES_MATCHING PATTERN "*.hpp")
install(DIRECTORY runtime/include/dvio/runtime DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/dvio
        FILES_MATCHING PATTERN "*.hpp")
install(TARGETS dvio_sdk dvio_core EXPORT dvioTargets
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
