# Thin command-line tools: each main only parses options and calls the library.
find_package(CLI11 REQUIRED)
gala_add_tool(gala-check SOURCES gala_check.cpp DEPS gala::check CLI11::CLI11)
gala_add_tool(gala-inspect SOURCES gala_inspect.cpp DEPS gala::io gala::shard CLI11::CLI11)
gala_add_tool(gala-make-example SOURCES gala_make_example.cpp DEPS gala::shard gala::io CLI11::CLI11)
# gala-convert: one source file per input format, registered in gala_convert.cpp
# (lerobot only where gala::io has the LeRobot reader: Arrow found, lib/io/CMakeLists.txt)
set(GALA_CONVERT_LEROBOT "")
if(GALA_HAVE_LEROBOT)
  set(GALA_CONVERT_LEROBOT convert_lerobot.cpp)
endif()
gala_add_tool(gala-convert SOURCES gala_convert.cpp convert_common.cpp convert_mano.cpp convert_egodex.cpp convert_droid.cpp convert_joints.cpp
  convert_rewrite.cpp ${GALA_CONVERT_LEROBOT}
  DEPS gala::shard gala::io CLI11::CLI11)
gala_add_tool(gala-retrieval SOURCES gala_retrieval.cpp DEPS gala::eval CLI11::CLI11)
gala_add_tool(gala-probe SOURCES gala_probe.cpp DEPS gala::eval CLI11::CLI11)
# feature files of the baselines (native kinematics)
gala_add_tool(gala-features SOURCES gala_features.cpp DEPS gala::eval CLI11::CLI11)
# looking at an embodiment spec before converting data: printout, pictures, axes check
gala_add_tool(gala-embodiment SOURCES embodiment.cpp DEPS gala::embodiment CLI11::CLI11)
# pair sets, and the libtorch trainer's tools when it is built
gala_add_tool(gala-pairs SOURCES gala_pairs.cpp DEPS gala::pairs CLI11::CLI11)
# pictures of datasets, episodes and pairs (PNG, MP4)
gala_add_tool(gala-render SOURCES gala_render.cpp DEPS gala::preview CLI11::CLI11)
# the synthetic multi-embodiment benchmark in the raw layouts (gala-convert reads it)
gala_add_tool(gala-synth SOURCES gala_synth.cpp DEPS gala::synth CLI11::CLI11)
if(TARGET gala_train)
  gala_add_tool(gala-train SOURCES gala_train.cpp DEPS gala::train CLI11::CLI11)
  gala_add_tool(gala-encode SOURCES gala_encode.cpp DEPS gala::train CLI11::CLI11)
endif()
