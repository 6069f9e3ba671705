# Every example is also a test.
if(NOT TARGET gala-make-example)
  return()  # the quickstart needs gala::io's tools (GALA_SKIP_MODULES)
endif()
add_test(NAME example_quickstart
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/quickstart.sh ${CMAKE_BINARY_DIR}/bin ${CMAKE_BINARY_DIR}/example-quickstart
          ${PROJECT_SOURCE_DIR})
set_tests_properties(example_quickstart PROPERTIES TIMEOUT 300
  PASS_REGULAR_EXPRESSION "done: dataset in")
