gala_add_benchmark(shard_bench SOURCES shard_bench.cpp DEPS gala::shard gala::check gala::core)
