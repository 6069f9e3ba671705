# Geometry benchmarks. PCL is only a comparison baseline here, so it is found here and
# nowhere in lib/; its call lives in pcl_fps.cpp, compiled without -march flags (Debian's
# PCL is built for baseline x86-64 and mismatched Eigen alignment crashes it).
# PCL is found once in the top-level CMakeLists.txt
gala_add_benchmark(geometry_bench
  SOURCES geometry_bench.cpp pcl_fps.cpp
  DEPS gala::geometry ${PCL_LIBRARIES})
target_include_directories(geometry_bench PRIVATE ${PCL_INCLUDE_DIRS})
