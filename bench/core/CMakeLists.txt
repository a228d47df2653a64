dvio_add_benchmark(bench_kernel SOURCES bench_kernel.cpp LIBRARIES dvio_core)
