# OpenCV decodes camera frames for the visual branch (image.cpp); it stays private.
gala_module(pairs REQUIRES shard geometry core
  PRIVATE_PACKAGES Threads "OpenCV 4 COMPONENTS core imgproc imgcodecs")
gala_add_module(pairs
  SOURCES sampler.cpp episode_cache.cpp loader.cpp pair_file.cpp latent_codes.cpp features.cpp image.cpp annotations.cpp
  PUBLIC_DEPS gala::shard gala::geometry gala::core
  PRIVATE_DEPS Threads::Threads opencv_core opencv_imgproc opencv_imgcodecs)
target_include_directories(gala_pairs SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
