gala_add_benchmark(pairs_bench SOURCES pairs_bench.cpp DEPS gala::pairs gala::shard gala::io)
