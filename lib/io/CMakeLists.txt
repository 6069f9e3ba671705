# Readers and writers of outside formats: raw dataset readers and converters (DROID, joint
# logs, MANO sequences, EgoDex, video) and PLY/PCD export. PCL, OpenCV and HDF5 stay here.
# Every .cpp in this folder is part of the module. PCL's io component links VTK, whose
# VTK::mpi needs the C language enabled (the top-level project enables it).
gala_module(io REQUIRES shard embodiment human core
  PRIVATE_PACKAGES "PCL 1.13 COMPONENTS common filters io"
                   "OpenCV 4 COMPONENTS core imgproc imgcodecs videoio"
                   "HDF5 COMPONENTS CXX")
file(GLOB GALA_IO_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(SORT GALA_IO_SOURCES)
gala_add_module(io
  SOURCES ${GALA_IO_SOURCES}
  PUBLIC_DEPS gala::shard gala::embodiment gala::human gala::core
  PRIVATE_DEPS ${PCL_LIBRARIES} HDF5::HDF5 opencv_core opencv_imgproc opencv_imgcodecs opencv_videoio)
target_include_directories(gala_io SYSTEM PRIVATE ${PCL_INCLUDE_DIRS} ${OpenCV_INCLUDE_DIRS})
target_compile_definitions(gala_io PRIVATE ${PCL_DEFINITIONS})
