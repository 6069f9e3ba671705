# gala::shard must stay light: an installed consumer of it alone needs no heavy package
# (tests/install/shard_only checks that); keep PCL, OpenCV, HDF5 and the like out of here.
gala_module(shard REQUIRES core geometry
  PUBLIC_PACKAGES "nlohmann_json 3"
  PRIVATE_PACKAGES zstd)
gala_add_module(shard
  SOURCES format.cpp episode.cpp stats.cpp manifest.cpp writer.cpp reader.cpp synthetic.cpp summary.cpp batch.cpp rewrite.cpp
  PUBLIC_DEPS gala::core nlohmann_json::nlohmann_json
  PRIVATE_DEPS gala::geometry zstd::libzstd_shared)
target_compile_definitions(gala_shard PRIVATE GALA_VERSION="${PROJECT_VERSION}")
