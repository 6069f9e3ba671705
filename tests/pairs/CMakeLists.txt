gala_add_test(pairs_test SOURCES sampler_test.cpp pair_file_test.cpp latent_codes_test.cpp cli_test.cpp
  DEPS gala::pairs gala::geometry gala::shard)
add_dependencies(pairs_test gala-pairs)
