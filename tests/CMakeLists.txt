# Tests mirror lib/: one GoogleTest binary per module, plus CLI tests of every tool.
find_package(GTest REQUIRED)
include(GoogleTest)
foreach(d core geometry shard check embodiment human io pairs train eval tools install crash docs)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${d}/CMakeLists.txt AND NOT d IN_LIST GALA_SKIP_MODULES)
    add_subdirectory(${d})
  endif()
endforeach()
