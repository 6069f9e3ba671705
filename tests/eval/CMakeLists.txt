gala_add_test(eval_test SOURCES retrieval_test.cpp probe_metrics_test.cpp probe_test.cpp native_features_test.cpp
  DEPS gala::eval gala::geometry gala::shard gala::pairs)
add_dependencies(eval_test gala-probe gala-retrieval gala-features)
