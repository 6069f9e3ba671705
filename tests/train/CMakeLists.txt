# Trainer tests: registered only when the libtorch trainer is built. They include no
# torch header (train/ops.h and train/trainer.h are torch-free), so they compile fast.
if(NOT TARGET gala_train OR NOT TARGET gala_io)
  return()
endif()
gala_add_test(train_test
  SOURCES ops_test.cpp config_test.cpp trainer_test.cpp cli_test.cpp distributed_test.cpp
  DEPS gala::train gala::pairs gala::geometry gala::shard gala::io)
add_dependencies(train_test gala-train gala-encode)
