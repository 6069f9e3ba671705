gala_add_test(eval_test SOURCES retrieval_test.cpp probe_metrics_test.cpp DEPS gala::eval gala::geometry)
