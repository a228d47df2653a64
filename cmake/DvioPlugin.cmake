# dvio_add_plugin(NAME SOURCES ... [LIBRARIES ...]): one dvio plugin as a loadable module named
# dvio_<NAME>.so (the loader's file name rule), built against the SDK only (dvio::sdk), with hidden
# visibility (the SDK interface types stay visible: DVIO_VISIBLE), linked with --no-undefined so that
# a plugin reaching for a host symbol fails at link time instead of at load time.  Its ABI stamp is
# DVIO_SDK_ABI_MAJOR from the dvio/version.hpp it is compiled against (DVIO_PLUGIN_EXPORT), i.e. the
# installed header when built through find_package(dvio).
#
# Used in two places (docs/plugin-guide.md):
#  - in the dvio tree: the library lands in ${DVIO_BUILD_PLUGIN_DIR} (the build tree's plugins/
#    folder the host searches) and installs to ${DVIO_INSTALL_PLUGIN_DIR} (lib/dvio/plugins);
#  - from the installed package (find_package(dvio)): unless the project sets those two variables,
#    the library lands in ${CMAKE_BINARY_DIR} (point the config's plugin_path or DVIO_PLUGIN_PATH at
#    the build folder) and installs to the project's ${CMAKE_INSTALL_LIBDIR}/dvio/plugins.
#
# The created target is dvio_plugin_<NAME>.
include_guard(GLOBAL)

function(dvio_add_plugin NAME)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBRARIES" ${ARGN})
  if(ARG_UNPARSED_ARGUMENTS)
    message(FATAL_ERROR "dvio_add_plugin(${NAME}): unexpected arguments '${ARG_UNPARSED_ARGUMENTS}' "
                        "(usage: dvio_add_plugin(NAME SOURCES file.cpp ... [LIBRARIES target ...])).")
  endif()
  if(NOT ARG_SOURCES)
    message(FATAL_ERROR "dvio_add_plugin(${NAME}): no SOURCES given.")
  endif()
  if(NOT NAME MATCHES "^[A-Za-z0-9_]+$")
    message(FATAL_ERROR "dvio_add_plugin(${NAME}): a plugin name may only hold letters, digits and '_' "
                        "(it is the config's plugin key and the file name dvio_<NAME>.so).")
  endif()
  if(NOT TARGET dvio::sdk)
    message(FATAL_ERROR "dvio_add_plugin(${NAME}): target dvio::sdk is not defined; call find_package(dvio) first.")
  endif()

  set(target dvio_plugin_${NAME})
  add_library(${target} MODULE ${ARG_SOURCES})
  target_link_libraries(${target} PRIVATE dvio::sdk ${ARG_LIBRARIES})
  if(TARGET dvio_warnings)
    target_link_libraries(${target} PRIVATE dvio_warnings)
  endif()
  target_compile_features(${target} PRIVATE cxx_std_17)
  set_target_properties(${target} PROPERTIES
    PREFIX ""
    SUFFIX ".so"
    OUTPUT_NAME dvio_${NAME}
    CXX_VISIBILITY_PRESET hidden
    VISIBILITY_INLINES_HIDDEN ON)
  if(CMAKE_SYSTEM_NAME STREQUAL "Linux")
    target_link_options(${target} PRIVATE "LINKER:--no-undefined")
  endif()

  if(DEFINED DVIO_BUILD_PLUGIN_DIR)
    set(build_dir ${DVIO_BUILD_PLUGIN_DIR})
  else()
    set(build_dir ${CMAKE_BINARY_DIR})
  endif()
  set_target_properties(${target} PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${build_dir})

  if(DEFINED DVIO_INSTALL_PLUGIN_DIR)
    set(install_dir ${DVIO_INSTALL_PLUGIN_DIR})
  else()
    include(GNUInstallDirs)
    set(install_dir ${CMAKE_INSTALL_LIBDIR}/dvio/plugins)
  endif()
  install(TARGETS ${target} LIBRARY DESTINATION ${install_dir})

  # Every plugin of this build, for targets that need them all (tests/sdk installs the build).
  set_property(GLOBAL APPEND PROPERTY DVIO_PLUGIN_TARGETS ${target})
endfunction()
