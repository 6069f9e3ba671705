gala_add_test(check_test
  SOURCES check_test.cpp damage_test.cpp
  DEPS gala::check gala::shard)
