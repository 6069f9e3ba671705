# Downstream project of the install test: uses gala only through find_package(gala).
cmake_minimum_required(VERSION 3.22)
project(down C CXX)
set(CMAKE_CXX_STANDARD 20)
find_package(gala REQUIRED)
add_executable(down main.cpp)
target_link_libraries(down PRIVATE gala::shard gala::check gala::embodiment gala::human gala::io)
