gala_add_test(shard_test
  SOURCES format_test.cpp stats_test.cpp roundtrip_test.cpp manifest_test.cpp fixture_test.cpp synthetic_test.cpp batch_test.cpp
    sparse_sides_test.cpp
  DEPS gala::shard gala::geometry)
