# Geometry benchmarks. PCL is only a comparison baseline here (gala::geometry does not use
# it), so the benchmark finds it itself; its call lives in pcl_fps.cpp, compiled without -march flags (Debian's
# PCL is built for baseline x86-64 and mismatched Eigen alignment crashes it).
find_package(PCL 1.13 REQUIRED COMPONENTS common filters)
gala_add_benchmark(geometry_bench
  SOURCES geometry_bench.cpp pcl_fps.cpp
  DEPS gala::geometry ${PCL_LIBRARIES})
target_include_directories(geometry_bench PRIVATE ${PCL_INCLUDE_DIRS})
