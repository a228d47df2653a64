# DVL-aided enhancement (paper Sec. IV) and keyframe policy (Sec. III.F): cost per feature / frame.
dvio_add_benchmark(bench_enhancer SOURCES bench_enhancer.cpp LIBRARIES dvio_core)  # the state by hand: testing::kernelAccess()
target_include_directories(bench_enhancer PRIVATE ${PROJECT_SOURCE_DIR}/plugins/dvl_enhancer
  ${PROJECT_SOURCE_DIR}/plugins/keyframe ${PROJECT_SOURCE_DIR}/tests/plugins_enhancer)
