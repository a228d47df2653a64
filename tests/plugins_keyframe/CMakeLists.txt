# keyframe plugin: the policy logic (header compiled directly) and the plugin as the host loads it,
# against the shared test kernel of tests/plugins_dvl.
dvio_add_test(test_keyframe_policy SOURCES test_keyframe_policy.cpp LIBRARIES dvio::sdk)
target_include_directories(test_keyframe_policy PRIVATE ${PROJECT_SOURCE_DIR}/plugins/keyframe
  ${PROJECT_SOURCE_DIR}/tests/plugins_dvl)
add_dependencies(test_keyframe_policy dvio_plugin_keyframe)
