# Visual MSCKF plugin (issue 5): back-end math, front end on synthetic images, and the plugin's
# frame pipeline against the SDK's test kernel (the production filter core).  The tests compile the plugin's own code through
# its static core library.
dvio_add_test(test_visual_msckf_math
  SOURCES test_camera_jacobians.cpp test_triangulation.cpp test_msckf_update.cpp
  LIBRARIES dvio_visual_msckf_core)
dvio_add_test(test_visual_front_end
  SOURCES test_front_end.cpp test_clahe.cpp
  LIBRARIES dvio_visual_msckf_core)
dvio_add_test(test_visual_msckf_pipeline
  SOURCES test_pipeline.cpp
  LIBRARIES dvio_visual_msckf_core dvio_core)
