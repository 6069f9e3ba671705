find_package(Threads REQUIRED)
gala_add_module(pairs
  SOURCES sampler.cpp loader.cpp pair_file.cpp latent_codes.cpp
  PUBLIC_DEPS gala::shard gala::geometry gala::core
  PRIVATE_DEPS Threads::Threads)
