# Embodiment benchmarks: cloud-frames per second per core (sample-once and FPS paths).
gala_add_benchmark(embodiment_bench SOURCES embodiment_bench.cpp DEPS gala::embodiment gala::core)
target_compile_definitions(embodiment_bench PRIVATE GALA_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
