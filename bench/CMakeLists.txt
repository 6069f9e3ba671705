# Benchmarks (Google Benchmark); not part of the pass/fail test suite. Run them from
# build/bench/ and report the figures in the issue notes.
find_package(benchmark REQUIRED)
function(gala_add_benchmark name)
  cmake_parse_arguments(B "" "" "SOURCES;DEPS" ${ARGN})
  add_executable(${name} ${B_SOURCES})
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bench)
  target_link_libraries(${name} PRIVATE ${B_DEPS} benchmark::benchmark_main)
endfunction()
foreach(d geometry shard check embodiment human io pairs train)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${d}/CMakeLists.txt AND NOT d IN_LIST GALA_SKIP_MODULES)
    add_subdirectory(${d})
  endif()
endforeach()
