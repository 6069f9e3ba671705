# gala::render: the drawing every gala picture shares (RGB images, orthographic views,
# depth-sorted point splats, coloured parts and sides, the common frame's axes, text,
# scale bars) and the PNG and MP4 encoders. OpenCV stays private: the headers speak only
# Image and Eigen. gala::embodiment (gala-embodiment --render) and gala::preview
# (gala-render) draw with it.
gala_module(render REQUIRES core
  PUBLIC_PACKAGES "Eigen3 3.4 NO_MODULE"
  PRIVATE_PACKAGES "OpenCV 4 COMPONENTS core imgproc imgcodecs videoio")
gala_add_module(render
  SOURCES image.cpp canvas.cpp view.cpp palette.cpp video.cpp
  PUBLIC_DEPS gala::core Eigen3::Eigen
  PRIVATE_DEPS opencv_core opencv_imgproc opencv_imgcodecs opencv_videoio)
target_include_directories(gala_render SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
