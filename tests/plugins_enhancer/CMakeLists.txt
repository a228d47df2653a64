# dvl_enhancer plugin: the geometry of paper Sec. IV (headers compiled directly), the enhancer on an
# analytic plane scene, and the plugin as the host loads it against the shared test kernel of
# tests/plugins_dvl.
dvio_add_test(test_enhancer_geometry SOURCES test_enhancer_geometry.cpp LIBRARIES dvio::sdk)
target_include_directories(test_enhancer_geometry PRIVATE ${PROJECT_SOURCE_DIR}/plugins/dvl_enhancer)
dvio_add_test(test_feature_enhancer SOURCES test_feature_enhancer.cpp LIBRARIES dvio::sdk)
target_include_directories(test_feature_enhancer PRIVATE ${PROJECT_SOURCE_DIR}/plugins/dvl_enhancer
  ${PROJECT_SOURCE_DIR}/tests/plugins_dvl)
add_dependencies(test_feature_enhancer dvio_plugin_dvl_enhancer)
