# Readers and writers of outside formats. PCL is confined to this module.
gala_add_module(io
  SOURCES cloud_export.cpp
  PUBLIC_DEPS gala::shard gala::core
  PRIVATE_DEPS ${PCL_LIBRARIES})
target_include_directories(gala_io SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_compile_definitions(gala_io PRIVATE ${PCL_DEFINITIONS})
