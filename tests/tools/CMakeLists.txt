# The tools tested as programs: exit codes, messages, outputs.
if(NOT TARGET gala_io OR NOT TARGET gala-check)
  return()
endif()
gala_add_test(tools_test SOURCES tools_test.cpp DEPS gala::shard gala::io gala::core)
add_dependencies(tools_test gala-check gala-inspect gala-make-example gala-convert)
target_compile_definitions(tools_test PRIVATE GALA_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
