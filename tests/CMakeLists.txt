# Tests mirror lib/: one GoogleTest binary per module, plus CLI tests of every tool.
find_package(GTest REQUIRED)
include(GoogleTest)
# A module's tests are added when the module is built (GALA_SKIP_MODULES leaves some
# out, with the modules that link them); the other folders say what they need.
foreach(d core geometry render shard check embodiment human io pairs train eval synth)
  if(TARGET gala_${d})
    add_subdirectory(${d})
  endif()
endforeach()
foreach(d tools install cmake crash docs study)
  add_subdirectory(${d})
endforeach()
