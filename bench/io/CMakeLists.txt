# Benchmarks of the raw-format readers and converters.
find_package(HDF5 REQUIRED COMPONENTS CXX)
gala_add_benchmark(human_convert_bench SOURCES human_convert_bench.cpp DEPS gala::io gala::human HDF5::HDF5)
# Robot conversion end to end (DROID layout without images, joint logs): cloud-frames/s/core.
gala_add_benchmark(io_bench SOURCES io_bench.cpp DEPS gala::io HDF5::HDF5)
target_compile_definitions(io_bench PRIVATE GALA_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
