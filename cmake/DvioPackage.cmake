# Install rules that belong to the whole project (included last by the top-level CMakeLists.txt):
# the configs and the CMake package, so that a plugin project builds with
#
#   find_package(dvio REQUIRED)                   # dvio::sdk (and dvio::core for host programs)
#   dvio_add_plugin(heading SOURCES heading.cpp)  # installs to <its prefix>/lib/dvio/plugins
#
# Layout under the prefix (docs/plugin-guide.md): bin/dvio, lib/libdvio_core.so*, include/dvio/,
# lib/dvio/plugins/dvio_*.so, share/dvio/configs/, lib/cmake/dvio/.
include(CMakePackageConfigHelpers)

set(DVIO_INSTALL_CMAKEDIR ${CMAKE_INSTALL_LIBDIR}/cmake/dvio)

# The cases and the scenarios: `dvio sim` finds <prefix>/share/dvio/configs/scenarios from its own
# location, and a user starts from the installed case files.
install(DIRECTORY ${PROJECT_SOURCE_DIR}/configs/ DESTINATION ${CMAKE_INSTALL_DATADIR}/dvio/configs
        FILES_MATCHING PATTERN "*.yaml")

install(EXPORT dvioTargets NAMESPACE dvio:: DESTINATION ${DVIO_INSTALL_CMAKEDIR} FILE dvioTargets.cmake)
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/dvioConfig.cmake.in
  ${PROJECT_BINARY_DIR}/package/dvioConfig.cmake
  INSTALL_DESTINATION ${DVIO_INSTALL_CMAKEDIR}
  PATH_VARS CMAKE_INSTALL_INCLUDEDIR)
# SameMajorVersion: the SDK ABI is bumped with the major version (core/include/dvio/version.hpp).
write_basic_package_version_file(${PROJECT_BINARY_DIR}/package/dvioConfigVersion.cmake
  VERSION ${PROJECT_VERSION} COMPATIBILITY SameMajorVersion)
install(FILES ${PROJECT_BINARY_DIR}/package/dvioConfig.cmake ${PROJECT_BINARY_DIR}/package/dvioConfigVersion.cmake
              ${PROJECT_SOURCE_DIR}/cmake/DvioPlugin.cmake
        DESTINATION ${DVIO_INSTALL_CMAKEDIR})
