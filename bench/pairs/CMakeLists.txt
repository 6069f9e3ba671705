if(NOT TARGET gala_io)
  return()
endif()
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs)
gala_add_benchmark(pairs_bench SOURCES pairs_bench.cpp
  DEPS gala::pairs gala::shard gala::io opencv_core opencv_imgproc opencv_imgcodecs)
target_include_directories(pairs_bench SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
