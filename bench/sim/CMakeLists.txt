# Simulator speed (docs/performance.md): the 20-minute icewater scenario in features mode must
# generate in under 30 s.
dvio_add_benchmark(bench_sim SOURCES bench_sim.cpp LIBRARIES dvio_sim dvio_core dvio_sources)
target_compile_definitions(bench_sim PRIVATE DVIO_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                             DVIO_BENCH_TMP="${CMAKE_BINARY_DIR}/bench_tmp")
