gala_module(check REQUIRES shard core PRIVATE_PACKAGES zstd TBB)
gala_add_module(check
  SOURCES check.cpp
  PUBLIC_DEPS gala::shard gala::core
  PRIVATE_DEPS zstd::libzstd_shared TBB::tbb)
