# Fuzz harnesses for every parser a user's file reaches (fuzz/README.md). Each harness
# (<name>_fuzz.cpp) builds two ways:
#   fuzz_replay_<name>  any compiler, part of the test suite: seeds, regression inputs and
#                       a few seconds of seeded mutations (a short fuzz pass);
#   fuzz_<name>         with GALA_BUILD_FUZZERS (clang): a libFuzzer target.
find_package(HDF5 REQUIRED COMPONENTS CXX)

# MUTATIONS: replay inputs in the suite, sized to about two seconds here
function(gala_fuzz_harness name)
  cmake_parse_arguments(F "" "MUTATIONS" "SOURCES;DEPS" ${ARGN})
  if(NOT F_MUTATIONS)
    set(F_MUTATIONS 2000)
  endif()
  gala_modules_built(built ${F_DEPS})
  if(NOT built)
    return()
  endif()
  set(sources ${name}_fuzz.cpp fuzz_util.cpp ${F_SOURCES})
  set(targets "")
  if(GALA_BUILD_TESTS)
    add_executable(fuzz_replay_${name} ${sources} replay_main.cpp)
    list(APPEND targets fuzz_replay_${name})
    # regressions-hdf5/: inputs on which an HDF5 without gala's patches crashes or hangs
    set(dirs ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${name})
    if(GALA_HDF5_PATCHED AND IS_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/regressions-hdf5/${name})
      list(APPEND dirs ${CMAKE_CURRENT_SOURCE_DIR}/regressions-hdf5/${name})
    endif()
    add_test(NAME fuzz_replay_${name} COMMAND fuzz_replay_${name} --mutations ${F_MUTATIONS} ${dirs})
    set_tests_properties(fuzz_replay_${name} PROPERTIES TIMEOUT 120 LABELS fuzz ENVIRONMENT GALA_CACHE_DIR=off)
  endif()
  if(GALA_BUILD_FUZZERS)
    add_executable(fuzz_${name} ${sources} libfuzzer_entry.cpp)
    target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
    list(APPEND targets fuzz_${name})
  endif()
  foreach(t ${targets})
    set_target_properties(${t} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/fuzz)
    target_compile_options(${t} PRIVATE ${GALA_WARNINGS})
    target_compile_definitions(${t} PRIVATE GALA_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
    target_link_libraries(${t} PRIVATE ${F_DEPS} gala::core HDF5::HDF5)
  endforeach()
endfunction()

gala_fuzz_harness(shard DEPS gala::shard gala::check)
gala_fuzz_harness(manifest DEPS gala::shard gala::check)
gala_fuzz_harness(pair_file DEPS gala::pairs gala::shard)
gala_fuzz_harness(embodiment DEPS gala::embodiment)
gala_fuzz_harness(joint_log DEPS gala::io gala::embodiment)
# against an HDF5 without gala's patches, 600: the seeded mutations stay clear of its hang
# on a damaged global heap (README)
if(GALA_HDF5_PATCHED)
  gala_fuzz_harness(human DEPS gala::io gala::human)
else()
  gala_fuzz_harness(human MUTATIONS 600 DEPS gala::io gala::human)
endif()
gala_fuzz_harness(droid DEPS gala::io gala::embodiment)
# the configuration code of the trainer is torch-free: compiled in, without libtorch
gala_fuzz_harness(train_config SOURCES ${PROJECT_SOURCE_DIR}/lib/train/config.cpp
  DEPS gala::pairs gala::shard)
