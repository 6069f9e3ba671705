find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs)
gala_add_test(pairs_test SOURCES sampler_test.cpp mixture_test.cpp pair_file_test.cpp latent_codes_test.cpp features_test.cpp annotations_test.cpp cli_test.cpp image_test.cpp
  DEPS gala::pairs gala::geometry gala::shard opencv_core opencv_imgproc opencv_imgcodecs)
target_include_directories(pairs_test SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
add_dependencies(pairs_test gala-pairs)
