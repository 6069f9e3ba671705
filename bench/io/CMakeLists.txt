# Benchmarks of the raw-format readers and converters.
find_package(HDF5 REQUIRED COMPONENTS CXX)
gala_add_benchmark(human_convert_bench SOURCES human_convert_bench.cpp DEPS gala::io gala::human HDF5::HDF5)
