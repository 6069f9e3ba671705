# Tests of lib/synth: determinism, and the benchmark converted by the real gala-convert and
# checked by gala-check (ids, embodiments, motions, dropouts, camera frames against
# synth.json and annotations.jsonl).
if(NOT TARGET gala-synth OR NOT TARGET gala-convert OR NOT TARGET gala-check)
  return()
endif()
gala_add_test(synth_test SOURCES synth_test.cpp DEPS gala::synth gala::shard gala::render gala::geometry gala::embodiment gala::core)
add_dependencies(synth_test gala-synth gala-convert gala-check)
# the converted benchmark the SynthConverted tests share (written once per tool build)
target_compile_definitions(synth_test PRIVATE GALA_SYNTH_TEST_CACHE="${CMAKE_CURRENT_BINARY_DIR}/synth_cache")
