gala_add_benchmark(human_bench SOURCES human_bench.cpp DEPS gala::human)
