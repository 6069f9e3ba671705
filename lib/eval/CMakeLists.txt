# gala::eval: retrieval metrics and probe metrics (no torch).
gala_add_module(eval
  SOURCES retrieval.cpp probe_metrics.cpp
  PUBLIC_DEPS gala::core Eigen3::Eigen nlohmann_json::nlohmann_json
  PRIVATE_DEPS gala::geometry)
