gala_add_module(core
  SOURCES status.cpp log.cpp progress.cpp hash.cpp rng.cpp parallel.cpp file.cpp
  PUBLIC_DEPS fmt::fmt
  PRIVATE_DEPS TBB::tbb PkgConfig::XXHASH)
