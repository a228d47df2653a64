# Whole-run benchmark of the image path (issue 16): case 1 and case 8 on rendered PNG images, real-
# time factor, per-stage profile and peak RSS on one and two cores; case 8 in features mode at a
# fixed load (docs/performance.md).
if(TARGET dvio_core AND TARGET dvio_sim AND TARGET dvio_eval)
  dvio_add_benchmark(bench_image_run SOURCES bench_image_run.cpp LIBRARIES dvio_core dvio_sim dvio_eval dvio_sources dvio_visual_msckf_core CLI11::CLI11)
  target_compile_definitions(bench_image_run PRIVATE DVIO_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                                     DVIO_BENCH_TMP="${CMAKE_BINARY_DIR}/bench_tmp")
  add_dependencies(bench_image_run dvio_plugin_visual_msckf dvio_plugin_dvl_velocity dvio_plugin_pressure
                   dvio_plugin_dvl_enhancer dvio_plugin_keyframe dvio_plugin_dvl_imu_init)
endif()
