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
