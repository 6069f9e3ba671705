gala_add_test(core_test
  SOURCES status_test.cpp rng_test.cpp progress_test.cpp parallel_test.cpp file_test.cpp
  DEPS gala::core)
