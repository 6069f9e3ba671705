# Readers and writers of outside formats: raw dataset readers and converters (DROID, joint
# logs, LeRobot datasets, MANO sequences, EgoDex, video) and PLY/PCD export. PCL, OpenCV,
# HDF5 and Arrow stay here. Every .cpp in this folder is part of the module (lerobot*.cpp
# only with Arrow). PCL's io component links VTK, whose VTK::mpi needs the C language
# enabled (the top-level project enables it).
#
# LeRobot datasets are Parquet, read through Arrow C++ from the pinned pyarrow wheel in
# .venv (cmake/FindGalaArrow.cmake). Without Arrow the LeRobot reader and
# `gala-convert lerobot` are left out, with a warning; GALA_WITH_ARROW=OFF leaves them out
# without looking.
option(GALA_WITH_ARROW "build the LeRobot reader and gala-convert lerobot (Arrow/Parquet C++ from the pyarrow wheel)" ON)
set(GALA_IO_ARROW_PACKAGE "")
set(GALA_IO_ARROW_TARGET "")
set(GALA_HAVE_LEROBOT OFF)
if(GALA_WITH_ARROW)
  find_package(GalaArrow)
  if(GalaArrow_FOUND)
    set(GALA_IO_ARROW_PACKAGE GalaArrow)
    set(GALA_IO_ARROW_TARGET GalaArrow::parquet)
    set(GALA_HAVE_LEROBOT ON)
  else()
    message(WARNING "gala: the LeRobot reader and `gala-convert lerobot` are left out: no usable Arrow/Parquet C++ "
                    "(run scripts/setup.sh, set -DGALA_ARROW_DIR=<prefix>, or -DGALA_WITH_ARROW=OFF to silence this)")
  endif()
endif()
# read by tools/ and tests/ (sibling folders do not see this folder's variables)
set(GALA_HAVE_LEROBOT ${GALA_HAVE_LEROBOT} CACHE INTERNAL "gala::io has the LeRobot reader (Arrow found)")

gala_module(io REQUIRES shard embodiment human render core
  PRIVATE_PACKAGES "PCL 1.13 COMPONENTS common filters io"
                   "OpenCV 4 COMPONENTS core imgproc imgcodecs videoio"
                   "HDF5 COMPONENTS CXX"
                   ${GALA_IO_ARROW_PACKAGE})
file(GLOB GALA_IO_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
set(GALA_IO_INTERNAL_HEADERS "")
if(NOT GALA_HAVE_LEROBOT)
  list(FILTER GALA_IO_SOURCES EXCLUDE REGEX "/lerobot[^/]*\\.cpp$")
  file(GLOB GALA_IO_INTERNAL_HEADERS RELATIVE ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/lerobot*.h)
endif()
list(SORT GALA_IO_SOURCES)
gala_add_module(io
  SOURCES ${GALA_IO_SOURCES}
  PUBLIC_DEPS gala::shard gala::embodiment gala::human gala::render gala::core
  PRIVATE_DEPS ${PCL_LIBRARIES} HDF5::HDF5 opencv_core opencv_imgproc opencv_imgcodecs opencv_videoio
               ${GALA_IO_ARROW_TARGET}
  INTERNAL_HEADERS ${GALA_IO_INTERNAL_HEADERS})
target_include_directories(gala_io SYSTEM PRIVATE ${PCL_INCLUDE_DIRS} ${OpenCV_INCLUDE_DIRS})
target_compile_definitions(gala_io PRIVATE ${PCL_DEFINITIONS})
if(GALA_HAVE_LEROBOT)
  # consumers (gala-convert, the tests, find_package(gala)) see whether io/lerobot.h is built
  target_compile_definitions(gala_io PUBLIC GALA_HAVE_LEROBOT=1)
endif()
