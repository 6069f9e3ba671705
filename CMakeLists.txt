# gala: datasets of wrist-frame end-effector point clouds for geometry-aware latent actions.
cmake_minimum_required(VERSION 3.22)
# C is enabled only because VTK (pulled in by PCL's io component, in lib/io) needs MPI::MPI_C
project(gala VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "build type" FORCE)
endif()
find_program(GALA_CCACHE ccache)
if(GALA_CCACHE AND NOT CMAKE_CXX_COMPILER_LAUNCHER)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${GALA_CCACHE})
endif()

option(GALA_BUILD_TESTS "build the test suite" ON)
option(GALA_BUILD_BENCHMARKS "build the benchmarks (not part of the test suite)" ON)
option(GALA_BUILD_TRAINER "build the libtorch reference trainer" ON)
option(GALA_BUILD_TOOLS "build the command-line tools (off for the Python package's build, python/)" ON)
set(GALA_SKIP_MODULES "" CACHE STRING "modules to leave out of the build (developer use), e.g. human;embodiment")
set(GALA_SANITIZE "" CACHE STRING "sanitizers for every target, e.g. address,undefined (docs/building.md)")
option(GALA_BUILD_FUZZERS "build the libFuzzer harnesses in fuzz/ (clang only)" OFF)
if(GALA_SANITIZE)
  # UBSan findings stop the program, so that a test fails on them
  add_compile_options(-fsanitize=${GALA_SANITIZE} -fno-omit-frame-pointer -fno-sanitize-recover=all)
  add_link_options(-fsanitize=${GALA_SANITIZE})
endif()
if(GALA_BUILD_FUZZERS)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "GALA_BUILD_FUZZERS needs clang (libFuzzer): CC=clang CXX=clang++ cmake ...")
  endif()
  # coverage instrumentation for the library code the harnesses reach
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()

set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(GNUInstallDirs)
include(GalaHelpers)

# HDF5 (the human, io and synth modules): GALA_HDF5_DIR, else the 1.14.5 that
# scripts/build-hdf5.sh builds in .deps/ (scripts/setup.sh does), else the system's.
# Debian 12's 1.10.8 crashes or hangs on some damaged files that 1.14.5 refuses with an
# error (docs/building.md#hdf5).
set(GALA_HDF5_DIR "" CACHE PATH "an HDF5 prefix to build against (default: .deps/hdf5-1.14.5 when present, else the system's)")
set(GALA_HDF5_ROOT "${GALA_HDF5_DIR}")
if(NOT GALA_HDF5_ROOT AND EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/.deps/hdf5-1.14.5/include/H5public.h")
  set(GALA_HDF5_ROOT "${CMAKE_CURRENT_SOURCE_DIR}/.deps/hdf5-1.14.5")
endif()
# a build folder configured with another HDF5 (or before this choice existed: the
# system's) forgets what FindHDF5 cached then
if(NOT "${GALA_HDF5_CONFIGURED_ROOT}" STREQUAL "${GALA_HDF5_ROOT}")
  get_cmake_property(_gala_cached CACHE_VARIABLES)
  list(FILTER _gala_cached INCLUDE REGEX "^HDF5_")
  list(REMOVE_ITEM _gala_cached HDF5_ROOT)
  if(_gala_cached)
    message(STATUS "gala: HDF5 changes from '${GALA_HDF5_CONFIGURED_ROOT}' to '${GALA_HDF5_ROOT}': finding it again")
    foreach(_gala_v IN LISTS _gala_cached)
      unset(${_gala_v} CACHE)
    endforeach()
  endif()
endif()
set(GALA_HDF5_CONFIGURED_ROOT "${GALA_HDF5_ROOT}" CACHE INTERNAL "the HDF5 prefix this folder was configured with")
# an HDF5 with gala's patches (scripts/hdf5-patches/) leaves a mark, the SHA-256 of the
# patches and of scripts/build-hdf5.sh: tests and fuzz regressions of the faults they fix
# are run only against an HDF5 whose mark is that of the patches in this checkout
set(GALA_HDF5_PATCHED OFF)
set(_gala_mark "${GALA_HDF5_ROOT}/share/gala-hdf5-patches.sha256")
if(GALA_HDF5_ROOT AND EXISTS "${_gala_mark}")
  file(GLOB _gala_patches "${CMAKE_CURRENT_SOURCE_DIR}/scripts/hdf5-patches/*.patch")
  list(SORT _gala_patches)
  set(_gala_bytes "")
  foreach(_gala_f IN LISTS _gala_patches ITEMS "${CMAKE_CURRENT_SOURCE_DIR}/scripts/build-hdf5.sh")
    file(READ "${_gala_f}" _gala_text)
    string(APPEND _gala_bytes "${_gala_text}")
  endforeach()
  string(SHA256 _gala_want "${_gala_bytes}")
  file(STRINGS "${_gala_mark}" _gala_have LIMIT_COUNT 1)
  if(_gala_have STREQUAL _gala_want)
    set(GALA_HDF5_PATCHED ON)
  else()
    message(WARNING "gala: ${GALA_HDF5_ROOT} was built with other patches than scripts/hdf5-patches/ "
                    "holds now; scripts/build-hdf5.sh (or scripts/setup.sh) rebuilds it")
  endif()
  set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS "${_gala_mark}" ${_gala_patches})
endif()
if(GALA_HDF5_ROOT)
  if(NOT EXISTS "${GALA_HDF5_ROOT}/include/H5public.h")
    message(FATAL_ERROR "GALA_HDF5_DIR=${GALA_HDF5_ROOT} holds no HDF5 (include/H5public.h is missing)")
  endif()
  # the hint for the modules' own find_package(HDF5) (found there, as every package):
  # its static libraries, linked without exporting their symbols. Debian's 1.10.8 is
  # loaded beside it (PCL's VTK and OpenCV's GDAL link it, and h5py in a Python process
  # calls it): were 1.14.5's functions exported, 1.10.8's calls to its own functions
  # would bind to them.
  set(HDF5_ROOT "${GALA_HDF5_ROOT}")
  set(HDF5_USE_STATIC_LIBRARIES ON)
  add_link_options(LINKER:--exclude-libs,libhdf5.a:libhdf5_cpp.a)
  # its static target links ZLIB::ZLIB, which its package config does not find
  find_package(ZLIB REQUIRED)
  message(STATUS "gala: HDF5 from ${GALA_HDF5_ROOT} (gala's patches: ${GALA_HDF5_PATCHED})")
endif()

add_subdirectory(lib)
# installed tools find MuJoCo's library where the build found it (the wheel in .venv,
# cmake/FindGalaMuJoCo.cmake), as the built ones do through their build rpath
if(TARGET gala_embodiment AND GALA_MUJOCO_LIBRARY)
  get_filename_component(GALA_MUJOCO_LIBRARY_DIR ${GALA_MUJOCO_LIBRARY} DIRECTORY)
  list(APPEND CMAKE_INSTALL_RPATH ${GALA_MUJOCO_LIBRARY_DIR})
endif()
# and Arrow's (the pyarrow wheel, cmake/FindGalaArrow.cmake) where the LeRobot reader is built
if(TARGET gala_io AND GALA_HAVE_LEROBOT)
  get_filename_component(GALA_ARROW_LIBRARY_DIR ${GALA_ARROW_LIBRARY} DIRECTORY)
  list(APPEND CMAKE_INSTALL_RPATH ${GALA_ARROW_LIBRARY_DIR})
endif()
if(GALA_BUILD_TOOLS)
  add_subdirectory(tools)
endif()
if(GALA_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
  add_subdirectory(examples)
endif()
if(GALA_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()
if(GALA_BUILD_TESTS OR GALA_BUILD_FUZZERS)
  add_subdirectory(fuzz)  # replay harnesses in the suite; libFuzzer targets with GALA_BUILD_FUZZERS
endif()

# install + export so that find_package(gala [COMPONENTS ...]) works downstream: one
# component per module, each with its own targets and dependency files (gala_add_module);
# galaConfig.cmake loads only the requested components and the modules they link
include(CMakePackageConfigHelpers)
get_property(GALA_INSTALLED_MODULES GLOBAL PROPERTY GALA_MODULES)
configure_package_config_file(cmake/galaConfig.cmake.in ${CMAKE_CURRENT_BINARY_DIR}/galaConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/gala)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/galaConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/galaConfig.cmake ${CMAKE_CURRENT_BINARY_DIR}/galaConfigVersion.cmake
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/gala)
install(DIRECTORY schemas/ DESTINATION ${CMAKE_INSTALL_DATADIR}/gala/schemas)
# gala::embodiment's MuJoCo: its find module, used by galaConfig.cmake with the folder found here
install(FILES cmake/FindGalaMuJoCo.cmake DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/gala)
# gala::io's Arrow (the LeRobot reader), likewise
install(FILES cmake/FindGalaArrow.cmake DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/gala)
