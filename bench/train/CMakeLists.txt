# Trainer throughput; only with the libtorch trainer.
if(TARGET gala_train AND TARGET gala_io)
  gala_add_benchmark(train_bench SOURCES train_bench.cpp DEPS gala::train gala::shard gala::io)
endif()
