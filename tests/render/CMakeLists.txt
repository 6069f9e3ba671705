# gala::render (drawing, PNG, MP4) and gala::preview (episode, pair and dataset pictures);
# OpenCV only to read the MP4 files back (cv::VideoCapture) and decode PNGs.
if(NOT TARGET gala_preview)
  return()
endif()
find_package(OpenCV 4 REQUIRED COMPONENTS core imgcodecs videoio)
gala_add_test(render_test SOURCES render_test.cpp preview_test.cpp
  DEPS gala::preview gala::render gala::pairs gala::shard gala::geometry gala::core
       opencv_core opencv_imgcodecs opencv_videoio)
target_include_directories(render_test SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
