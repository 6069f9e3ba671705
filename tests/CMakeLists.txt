# Tests mirror lib/: one GoogleTest binary per module, plus CLI tests of every tool.
find_package(GTest REQUIRED)
include(GoogleTest)
add_subdirectory(core)
add_subdirectory(geometry)
add_subdirectory(shard)
add_subdirectory(check)
add_subdirectory(tools)
