gala_add_test(pairs_test SOURCES sampler_test.cpp pair_file_test.cpp DEPS gala::pairs gala::geometry gala::shard)
