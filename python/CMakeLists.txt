# The Python package `gala`: the extension module gala._gala (nanobind) over the C++
# library, built by scikit-build-core (pyproject.toml). The library comes from this
# checkout (the folder above), built here without tools, tests, benchmarks or the trainer
# and with only the modules the bindings use; only the extension is installed.
cmake_minimum_required(VERSION 3.22)
project(gala_python LANGUAGES C CXX)
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)

find_package(Python 3.9 REQUIRED COMPONENTS Interpreter Development.Module)
find_package(nanobind CONFIG REQUIRED)

set(GALA_BUILD_TESTS OFF CACHE BOOL "" FORCE)
set(GALA_BUILD_BENCHMARKS OFF CACHE BOOL "" FORCE)
set(GALA_BUILD_TRAINER OFF CACHE BOOL "" FORCE)
set(GALA_BUILD_TOOLS OFF CACHE BOOL "" FORCE)
set(GALA_WITH_ARROW OFF CACHE BOOL "" FORCE)
# modules the bindings do not use (io pulls in PCL/VTK, HDF5 readers of raw formats)
set(GALA_SKIP_MODULES "check;io;preview;eval" CACHE STRING "" FORCE)
# MuJoCo: the mujoco wheel of the Python that builds the package (pyproject.toml requires
# it to build and to run), found without importing it
execute_process(
  COMMAND ${Python_EXECUTABLE} -c
          "import importlib.util as u; s = u.find_spec('mujoco'); print(list(s.submodule_search_locations)[0] if s else '')"
  OUTPUT_VARIABLE _gala_py_mujoco OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
if(_gala_py_mujoco AND EXISTS "${_gala_py_mujoco}/include/mujoco/mujoco.h")
  set(GALA_MUJOCO_DIR "${_gala_py_mujoco}" CACHE PATH "the mujoco wheel of the building Python" FORCE)
endif()
# EXCLUDE_FROM_ALL: only the modules the extension links are built; their install rules
# are not part of the wheel (pyproject.toml installs the `python` component only)
add_subdirectory(${CMAKE_CURRENT_SOURCE_DIR}/.. gala EXCLUDE_FROM_ALL)

# lib/train/config.cpp is torch-free (YAML/JSON → options): the pair dataset reads a
# gala-train configuration exactly as gala-train does, without linking libtorch
nanobind_add_module(_gala NB_STATIC NOMINSIZE
  src/module.cpp src/errors.cpp src/dataset.cpp src/pairs.cpp src/embodiment.cpp src/mano.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/../lib/train/config.cpp)
target_include_directories(_gala PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src ${CMAKE_CURRENT_SOURCE_DIR}/../lib)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs)
target_include_directories(_gala SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
target_link_libraries(_gala PRIVATE gala::shard gala::pairs gala::embodiment gala::human gala::geometry gala::core
  opencv_core opencv_imgproc opencv_imgcodecs)
target_compile_options(_gala PRIVATE -Wall -Wextra -Wno-unused-parameter -Wno-missing-field-initializers)
# the static libraries linked in (gala's, nanobind's, HDF5 1.14.5's) export nothing: h5py's
# HDF5 1.10.8, in the same process, must bind to its own functions (top-level CMakeLists.txt)
target_link_options(_gala PRIVATE LINKER:--exclude-libs,ALL)
target_compile_definitions(_gala PRIVATE GALA_VERSION="${SKBUILD_PROJECT_VERSION}")
# MuJoCo's shared library at run time: the mujoco package beside gala in site-packages
# (the package's dependency), else where the build found it
if(GALA_MUJOCO_LIBRARY)
  get_filename_component(_gala_mujoco_dir ${GALA_MUJOCO_LIBRARY} DIRECTORY)
  set_target_properties(_gala PROPERTIES INSTALL_RPATH "$ORIGIN/../mujoco;${_gala_mujoco_dir}"
                                         BUILD_RPATH "${_gala_mujoco_dir}")
endif()
install(TARGETS _gala LIBRARY DESTINATION gala COMPONENT python)
