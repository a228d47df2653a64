# dvl_velocity plugin: model/Jacobian tests (no kernel needed) and the plugin against a test kernel.
dvio_add_test(test_dvl_velocity_model SOURCES test_dvl_velocity_model.cpp LIBRARIES dvio::sdk)
target_include_directories(test_dvl_velocity_model PRIVATE ${PROJECT_SOURCE_DIR}/plugins/dvl_velocity ${CMAKE_CURRENT_SOURCE_DIR})
dvio_add_test(test_dvl_velocity_plugin SOURCES test_dvl_velocity_plugin.cpp LIBRARIES dvio::sdk)
target_include_directories(test_dvl_velocity_plugin PRIVATE ${PROJECT_SOURCE_DIR}/plugins/dvl_velocity ${CMAKE_CURRENT_SOURCE_DIR})
add_dependencies(test_dvl_velocity_plugin dvio_plugin_dvl_velocity)
