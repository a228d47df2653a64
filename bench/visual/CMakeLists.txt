# Visual MSCKF benchmarks (issue 5): front end per frame at 808x620 (target median <= 5 ms) and
# the MSCKF update of 100 features over 11 clones (target median <= 1 ms).
dvio_add_benchmark(bench_visual
  SOURCES bench_visual.cpp
  LIBRARIES dvio_visual_msckf_core dvio_sim)
# The synthetic speckle images are shared with the unit tests.
target_include_directories(bench_visual PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/../../tests/plugins_visual)
