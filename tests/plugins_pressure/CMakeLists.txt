# pressure plugin: model/Jacobian tests and the plugin against the SDK's test kernel (production core).
dvio_add_test(test_pressure_model SOURCES test_pressure_model.cpp LIBRARIES dvio::sdk)
target_include_directories(test_pressure_model PRIVATE ${PROJECT_SOURCE_DIR}/plugins/pressure)
dvio_add_test(test_pressure_plugin SOURCES test_pressure_plugin.cpp LIBRARIES dvio_core)
target_include_directories(test_pressure_plugin PRIVATE ${PROJECT_SOURCE_DIR}/plugins/pressure
  ${PROJECT_SOURCE_DIR}/tests/plugins_dvl)
add_dependencies(test_pressure_plugin dvio_plugin_pressure)
add_dependencies(test_pressure_plugin dvio_plugin_dvl_velocity)
