# The documented GALA_SKIP_MODULES example (docs/building.md) configures: a fresh
# configuration of the project with that value, in a folder of its own (nothing built).
add_test(NAME cmake_skip_modules
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/skip_modules_test.sh ${PROJECT_SOURCE_DIR} ${CMAKE_BINARY_DIR}/skip-modules-test
          ${CMAKE_GENERATOR} ${CMAKE_C_COMPILER} ${CMAKE_CXX_COMPILER})
set_tests_properties(cmake_skip_modules PROPERTIES TIMEOUT 300 LABELS cmake)
