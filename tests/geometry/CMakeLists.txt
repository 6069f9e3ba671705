gala_add_test(geometry_test
  SOURCES types_test.cpp mesh_test.cpp sampling_test.cpp transform_test.cpp normalize_test.cpp chamfer_test.cpp
  DEPS gala::geometry)
# the bit-for-bit references of the vector kernels are plain scalar expressions: no
# fused multiply-add contraction there either
set_source_files_properties(transform_test.cpp PROPERTIES COMPILE_OPTIONS -ffp-contract=off)
