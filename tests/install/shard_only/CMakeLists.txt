# A consumer of gala::shard alone, as the install test configures it: every heavy package
# is hidden (find_package of it finds nothing), so the configuration fails if
# find_package(gala COMPONENTS shard) looks for one, i.e. if one enters shard's closure.
# install_test.sh also checks that the program links none of them.
cmake_minimum_required(VERSION 3.22)
project(shard_only CXX)  # no C: PCL's VTK, which needs it, must not be reached
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(GALA_COMPONENT shard CACHE STRING "the one component asked for")
set(GALA_INCLUDE_DIR "" CACHE PATH "the installed include folder (<prefix>/include)")

set(heavy PCL VTK OpenCV HDF5 CGAL embree mujoco GalaMuJoCo assimp urdfdom console_bridge Torch Boost)
foreach(p IN LISTS heavy)
  set(CMAKE_DISABLE_FIND_PACKAGE_${p} ON)
endforeach()
find_package(gala 0.1 REQUIRED COMPONENTS ${GALA_COMPONENT})

# only shard and the modules it links are loaded
foreach(m check embodiment human io pairs train eval)
  if(TARGET gala::${m})
    message(FATAL_ERROR "find_package(gala COMPONENTS shard) loaded gala::${m}")
  endif()
endforeach()

# the same program as the install test's shard program, with every installed shard header
file(GLOB headers RELATIVE ${GALA_INCLUDE_DIR} ${GALA_INCLUDE_DIR}/gala/shard/*.h)
set(body "// generated: every installed header of gala::shard\n")
foreach(h IN LISTS headers)
  string(APPEND body "#include <${h}>\n")
endforeach()
file(CONFIGURE OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/all_headers.h CONTENT "${body}" @ONLY)
add_executable(shard_only ${CMAKE_CURRENT_SOURCE_DIR}/../downstream/shard.cpp)
target_include_directories(shard_only PRIVATE ${CMAKE_CURRENT_BINARY_DIR})
target_link_libraries(shard_only PRIVATE gala::shard)
