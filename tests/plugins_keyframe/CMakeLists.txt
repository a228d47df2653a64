# keyframe plugin: the policy logic (header compiled directly) and the plugin as the host loads it,
# against the SDK's test kernel (dvio/testing/test_kernel.hpp: the production filter core).
dvio_add_test(test_keyframe_policy SOURCES test_keyframe_policy.cpp LIBRARIES dvio_core)
target_include_directories(test_keyframe_policy PRIVATE ${PROJECT_SOURCE_DIR}/plugins/keyframe
  ${PROJECT_SOURCE_DIR}/tests/plugins_dvl)
add_dependencies(test_keyframe_policy dvio_plugin_keyframe)
# The case configs of Table I (configs/caseNN.yaml): plugin rows, identical parameters, validation
# against the plugins' declarations (loads every plugin library, opens no data).
if(TARGET dvio_core)
  dvio_add_test(test_table1_cases SOURCES test_table1_cases.cpp LIBRARIES dvio_core)
  get_property(dvio_all_plugins GLOBAL PROPERTY DVIO_PLUGIN_TARGETS)
  add_dependencies(test_table1_cases ${dvio_all_plugins})
endif()
