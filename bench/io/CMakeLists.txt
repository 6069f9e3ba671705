# Benchmarks of the raw-format readers and converters.
find_package(HDF5 REQUIRED COMPONENTS CXX)
gala_add_benchmark(human_convert_bench SOURCES human_convert_bench.cpp DEPS gala::io gala::human HDF5::HDF5)
# Robot conversion end to end (DROID layout without images, joint logs): cloud-frames/s/core.
gala_add_benchmark(io_bench SOURCES io_bench.cpp droid_raw.cpp DEPS gala::io HDF5::HDF5)
target_compile_definitions(io_bench PRIVATE GALA_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# DROID-layout raw episodes for the whole-process benchmark (bench/convert_throughput.sh).
if(TARGET gala_io)
  add_executable(gala_bench_droid_raw droid_raw_main.cpp droid_raw.cpp)
  set_target_properties(gala_bench_droid_raw PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bench)
  target_link_libraries(gala_bench_droid_raw PRIVATE gala::io HDF5::HDF5)
endif()
