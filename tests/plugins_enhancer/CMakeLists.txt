# dvl_enhancer plugin: the geometry of paper Sec. IV (headers compiled directly), the enhancer on an
# analytic plane scene, and the plugin as the host loads it against the SDK's test kernel (the
# production filter core).
dvio_add_test(test_enhancer_geometry SOURCES test_enhancer_geometry.cpp LIBRARIES dvio::sdk)
target_include_directories(test_enhancer_geometry PRIVATE ${PROJECT_SOURCE_DIR}/plugins/dvl_enhancer)
dvio_add_test(test_feature_enhancer SOURCES test_feature_enhancer.cpp LIBRARIES dvio_core)
target_include_directories(test_feature_enhancer PRIVATE ${PROJECT_SOURCE_DIR}/plugins/dvl_enhancer
  ${PROJECT_SOURCE_DIR}/tests/plugins_dvl)
add_dependencies(test_feature_enhancer dvio_plugin_dvl_enhancer dvio_plugin_dvl_velocity)
# The enhancer in the whole filter on the icewater scenario, depths against the simulator's ice
# (label e2e: it runs 3 minutes of synthetic data in process, a few seconds).
if(TARGET dvio_sim AND TARGET dvio_core)
  dvio_add_test(test_enhancer_icewater SOURCES test_enhancer_icewater.cpp LIBRARIES dvio_core dvio_sim LABEL e2e)
  get_property(dvio_all_plugins GLOBAL PROPERTY DVIO_PLUGIN_TARGETS)
  add_dependencies(test_enhancer_icewater ${dvio_all_plugins})
endif()
