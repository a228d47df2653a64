# Test-only plugins, kept out of the real plugin folder.
set(DVIO_TEST_PLUGIN_DIR ${CMAKE_BINARY_DIR}/test_plugins)
foreach(tp sensor badabi nofactory nothing throwing init calib)
  set(name ${tp})
  if(tp STREQUAL "sensor")
    set(name testsensor)
  elseif(tp STREQUAL "init")
    set(name testinit)
  elseif(tp STREQUAL "calib")
    set(name testcalib)
  endif()
  add_library(dvio_testplugin_${tp} MODULE plugins/test_${tp}.cpp)
  target_link_libraries(dvio_testplugin_${tp} PRIVATE dvio::sdk dvio_warnings)
  set_target_properties(dvio_testplugin_${tp} PROPERTIES PREFIX "" OUTPUT_NAME dvio_${name}
    CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON
    LIBRARY_OUTPUT_DIRECTORY ${DVIO_TEST_PLUGIN_DIR})
endforeach()

dvio_add_test(test_core_propagation SOURCES test_propagation.cpp LIBRARIES dvio_core)
dvio_add_test(test_core_filter SOURCES test_filter_core.cpp LIBRARIES dvio_core)
# Issue 25 item 5: the kernel's preview of an update, one factorization of S per update, and the
# sensor-plugin base of the SDK (dvio/sensor_plugin.hpp).
dvio_add_test(test_core_preview_update SOURCES test_preview_update.cpp LIBRARIES dvio_core)
dvio_add_test(test_core_sensor_plugin SOURCES test_sensor_plugin.cpp LIBRARIES dvio_core)
# FEJ for Jacobians at the current estimate (issue 14): the observability constraint.
dvio_add_test(test_core_observability SOURCES test_observability.cpp LIBRARIES dvio_core)
dvio_add_test(test_core_config SOURCES test_config.cpp LIBRARIES dvio_core)
# Issue 25 item 5: the one strict YAML section reader and the one gap rule.
dvio_add_test(test_core_yaml_section SOURCES test_yaml_section.cpp LIBRARIES dvio_core)
dvio_add_test(test_core_loader SOURCES test_loader.cpp LIBRARIES dvio_core)
add_dependencies(test_core_loader dvio_testplugin_sensor dvio_testplugin_badabi dvio_testplugin_nofactory
                 dvio_testplugin_nothing dvio_testplugin_throwing)
dvio_add_test(test_core_event_loop SOURCES test_event_loop.cpp LIBRARIES dvio_core)
# Issue 25 item 3: one merge of the streams, one time rule.
dvio_add_test(test_core_stream_merger SOURCES test_stream_merger.cpp LIBRARIES dvio_core)
# Issue 25 item 2: the two-phase life cycle (configure -> bind); a missing or mistyped calibration
# is an error at start naming both plugins.
dvio_add_test(test_core_bind SOURCES test_bind.cpp LIBRARIES dvio_core)
add_dependencies(test_core_bind dvio_testplugin_calib dvio_testplugin_init)
add_dependencies(test_core_event_loop dvio_testplugin_sensor dvio_testplugin_init)
# Issue 13 items 2-3: meta.yaml calibration only for sensors with data; IMU noise from the data.
dvio_add_test(test_core_sensor_setup SOURCES test_sensor_setup.cpp LIBRARIES dvio_core dvio_sources)
add_dependencies(test_core_sensor_setup dvio_testplugin_sensor dvio_testplugin_init)
# Issue 17 item 3 on the streaming sources: the IMU guard as it streams.
dvio_add_test(test_core_imu_guard SOURCES test_imu_guard.cpp LIBRARIES dvio_core)

# Issue 25 item 1: through a const State nothing can be mutated, and no plugin can make the
# kernel's passkey.  The compiler runs on snippets (tests/core/const_state) that must fail for the
# named reason, after a control snippet that must compile with the same flags and include paths.
add_test(NAME ConstState.CompileFail
  COMMAND ${CMAKE_COMMAND} -DCXX=${CMAKE_CXX_COMPILER} -DDIR=${CMAKE_CURRENT_SOURCE_DIR}/const_state
          "-DINCLUDES=${PROJECT_SOURCE_DIR}/core/include;$<JOIN:$<TARGET_PROPERTY:Eigen3::Eigen,INTERFACE_INCLUDE_DIRECTORIES>,;>;$<JOIN:$<TARGET_PROPERTY:Boost::headers,INTERFACE_INCLUDE_DIRECTORIES>,;>"
          -P ${CMAKE_CURRENT_SOURCE_DIR}/const_state/check.cmake)
set_tests_properties(ConstState.CompileFail PROPERTIES LABELS unit)
