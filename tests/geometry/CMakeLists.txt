gala_add_test(geometry_test
  SOURCES types_test.cpp mesh_test.cpp sampling_test.cpp transform_test.cpp normalize_test.cpp chamfer_test.cpp
  DEPS gala::geometry)
