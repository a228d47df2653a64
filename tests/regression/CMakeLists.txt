# The CI regression matrix (label e2e): every configs/caseNN.yaml on the short scenarios of
# baseline.yaml, compared with it by `dvio matrix --baseline`; scripts/regenerate-baseline.sh
# rewrites the baseline.  Also a self-test of the comparison with temporary baselines.
if(TARGET dvio)
  dvio_add_test(test_regression_matrix SOURCES test_regression_matrix.cpp LIBRARIES yaml-cpp::yaml-cpp LABEL e2e)
  add_dependencies(test_regression_matrix dvio)
  foreach(p dvl_imu_init dvl_velocity pressure visual_msckf keyframe dvl_enhancer)
    if(TARGET dvio_plugin_${p})
      add_dependencies(test_regression_matrix dvio_plugin_${p})
    endif()
  endforeach()
endif()
