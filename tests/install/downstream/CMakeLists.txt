# Downstream project of the install test: uses gala only through find_package(gala). One
# program per component, linking that component alone: its source includes every
# installed header of the module (a header that needs more than its module's target, or
# a dependency the package config does not find, fails here) and calls into the library.
cmake_minimum_required(VERSION 3.22)
project(down C CXX)  # C: gala::io links PCL, whose VTK needs it
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(GALA_COMPONENTS "" CACHE STRING "the gala components to build a program for")
set(GALA_INCLUDE_DIR "" CACHE PATH "the installed include folder (<prefix>/include)")
find_package(gala 0.1 REQUIRED COMPONENTS ${GALA_COMPONENTS})

foreach(m IN LISTS GALA_COMPONENTS)
  if(NOT EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${m}.cpp)
    message(FATAL_ERROR "no downstream program for component ${m}: add tests/install/downstream/${m}.cpp")
  endif()
  file(GLOB headers RELATIVE ${GALA_INCLUDE_DIR} ${GALA_INCLUDE_DIR}/gala/${m}/*.h)
  if(NOT headers)
    message(FATAL_ERROR "no installed header under ${GALA_INCLUDE_DIR}/gala/${m}")
  endif()
  set(body "// generated: every installed header of gala::${m}\n")
  foreach(h IN LISTS headers)
    string(APPEND body "#include <${h}>\n")
  endforeach()
  file(CONFIGURE OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/${m}/all_headers.h CONTENT "${body}" @ONLY)
  add_executable(use_${m} ${m}.cpp)
  target_include_directories(use_${m} PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/${m})
  target_link_libraries(use_${m} PRIVATE gala::${m})
endforeach()
