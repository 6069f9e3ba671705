# Tests of lib/io: every *_test.cpp here is part of io_test. Raw files are written by the
# tests themselves in the datasets' own layouts.
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs videoio)
file(GLOB GALA_IO_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
list(SORT GALA_IO_TESTS)
gala_add_test(io_test SOURCES ${GALA_IO_TESTS}
  DEPS gala::io gala::shard gala::embodiment gala::human HDF5::HDF5 opencv_core opencv_imgproc opencv_imgcodecs opencv_videoio)
target_include_directories(io_test SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS} ${PCL_INCLUDE_DIRS})
target_link_libraries(io_test PRIVATE ${PCL_LIBRARIES})
