# Render and features-mode cost of the simulated camera (docs/performance.md).
dvio_add_benchmark(bench_sim_render SOURCES bench_sim_render.cpp LIBRARIES dvio_sim)
