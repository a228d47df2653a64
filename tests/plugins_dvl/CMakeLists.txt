# dvl_velocity plugin: model/Jacobian tests (no kernel needed) and the plugin against the SDK's test
# kernel (dvio/testing/test_kernel.hpp: the production filter core).
dvio_add_test(test_dvl_velocity_model SOURCES test_dvl_velocity_model.cpp LIBRARIES dvio::sdk)
target_include_directories(test_dvl_velocity_model PRIVATE ${PROJECT_SOURCE_DIR}/plugins/dvl_velocity ${CMAKE_CURRENT_SOURCE_DIR})
dvio_add_test(test_dvl_velocity_plugin SOURCES test_dvl_velocity_plugin.cpp LIBRARIES dvio_core)
target_include_directories(test_dvl_velocity_plugin PRIVATE ${PROJECT_SOURCE_DIR}/plugins/dvl_velocity ${CMAKE_CURRENT_SOURCE_DIR})
add_dependencies(test_dvl_velocity_plugin dvio_plugin_dvl_velocity)
# Issue 4's integration checks: configs/case06.yaml through the kernel on the simulator.
if(TARGET dvio_core AND TARGET dvio_sim)
  dvio_add_test(test_dvl_e2e SOURCES test_dvl_e2e.cpp LIBRARIES dvio_core dvio_sim LABEL e2e)
  add_dependencies(test_dvl_e2e dvio_plugin_dvl_velocity dvio_plugin_pressure dvio_plugin_dvl_imu_init)
endif()
