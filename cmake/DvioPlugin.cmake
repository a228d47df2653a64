# dvio_add_plugin(NAME SOURCES ...): one dvio plugin as a loadable module named dvio_<NAME>.so,
# built against the SDK only, with hidden visibility (the SDK interface types stay visible), placed
# where the host looks for it in the build tree and installed under lib/dvio/plugins.
function(dvio_add_plugin NAME)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBRARIES" ${ARGN})
  set(target dvio_plugin_${NAME})
  add_library(${target} MODULE ${ARG_SOURCES})
  if(TARGET dvio::sdk)
    target_link_libraries(${target} PRIVATE dvio::sdk ${ARG_LIBRARIES})
  endif()
  if(TARGET dvio_warnings)
    target_link_libraries(${target} PRIVATE dvio_warnings)
  endif()
  set_target_properties(${target} PROPERTIES
    PREFIX ""
    OUTPUT_NAME dvio_${NAME}
    CXX_VISIBILITY_PRESET hidden
    VISIBILITY_INLINES_HIDDEN ON)
  if(DEFINED DVIO_BUILD_PLUGIN_DIR)
    set_target_properties(${target} PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${DVIO_BUILD_PLUGIN_DIR})
  endif()
  if(DEFINED DVIO_INSTALL_PLUGIN_DIR)
    install(TARGETS ${target} LIBRARY DESTINATION ${DVIO_INSTALL_PLUGIN_DIR})
  endif()
endfunction()
