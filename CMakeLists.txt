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
