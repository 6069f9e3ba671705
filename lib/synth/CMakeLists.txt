# gala::synth: the synthetic multi-embodiment benchmark of gala-synth, written in the raw
# layouts the io converters read (DROID, joint logs, MANO sequences, EgoDex).
gala_module(synth REQUIRES io render embodiment human shard core
  PUBLIC_PACKAGES "Eigen3 3.4 NO_MODULE" "nlohmann_json 3"
  PRIVATE_PACKAGES "HDF5 COMPONENTS C")
gala_add_module(synth
  SOURCES script.cpp h5_writer.cpp panda.cpp robots.cpp humans.cpp benchmark.cpp video.cpp
  PUBLIC_DEPS gala::io gala::render gala::embodiment gala::human gala::shard gala::core Eigen3::Eigen nlohmann_json::nlohmann_json
  PRIVATE_DEPS HDF5::HDF5)
