# `dvio matrix` and `dvio sweep`: unit tests of their pieces (compiled from the app's sources) and
# end-to-end tests that run the built binary.
set(DVIO_MATRIX_APP_DIR ${PROJECT_SOURCE_DIR}/apps/dvio)
if(TARGET dvio_eval)
  dvio_add_test(test_matrix_units
    SOURCES test_matrix_units.cpp
            ${DVIO_MATRIX_APP_DIR}/matrix_common.cpp
            ${DVIO_MATRIX_APP_DIR}/matrix_baseline.cpp
            ${DVIO_MATRIX_APP_DIR}/sweep_plan.cpp
            ${DVIO_MATRIX_APP_DIR}/matrix_report.cpp
    LIBRARIES dvio_core dvio_eval)
  target_include_directories(test_matrix_units PRIVATE ${DVIO_MATRIX_APP_DIR})
endif()

if(TARGET dvio)
  dvio_add_test(test_matrix_cli SOURCES test_matrix_cli.cpp LIBRARIES dvio_core dvio_eval LABEL e2e)
  add_dependencies(test_matrix_cli dvio)
  # The runs load the real plugins from the build tree.
  foreach(p dvl_imu_init dvl_velocity pressure visual_msckf keyframe dvl_enhancer)
    if(TARGET dvio_plugin_${p})
      add_dependencies(test_matrix_cli dvio_plugin_${p})
    endif()
  endforeach()
endif()
