# gala::eval: retrieval metrics, probe metrics and the motion probe (no torch).
gala_module(eval REQUIRES core shard pairs geometry
  PUBLIC_PACKAGES "Eigen3 3.4 NO_MODULE" "nlohmann_json 3")
gala_add_module(eval
  SOURCES retrieval.cpp probe_metrics.cpp probe.cpp feature_source.cpp native_features.cpp
  PUBLIC_DEPS gala::core gala::shard gala::pairs Eigen3::Eigen nlohmann_json::nlohmann_json
  PRIVATE_DEPS gala::geometry)
