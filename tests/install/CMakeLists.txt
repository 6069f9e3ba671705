# find_package(gala) from an installed tree, as a downstream user does.
add_test(NAME install_export
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/install_test.sh ${CMAKE_BINARY_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/downstream
          ${CMAKE_BINARY_DIR}/install-test)
set_tests_properties(install_export PROPERTIES TIMEOUT 600 PASS_REGULAR_EXPRESSION "no findings")
