# An installed gala used through find_package(gala), as a downstream user does
# (install_test.sh): install_tree installs the build into a prefix and checks the
# installed headers; install_export builds and runs a program per component, each linking
# that component alone; install_shard_only configures a consumer of gala::shard alone with
# every heavy package hidden and checks that it links none of them.
set(GALA_INSTALL_WORK ${CMAKE_BINARY_DIR}/install-test)
set(GALA_INSTALL_SCRIPT ${CMAKE_CURRENT_SOURCE_DIR}/install_test.sh)
get_property(GALA_INSTALL_COMPONENTS GLOBAL PROPERTY GALA_MODULES)
add_test(NAME install_tree COMMAND ${GALA_INSTALL_SCRIPT} tree ${CMAKE_BINARY_DIR} ${GALA_INSTALL_WORK})
add_test(NAME install_export
  COMMAND ${GALA_INSTALL_SCRIPT} export ${GALA_INSTALL_WORK} ${CMAKE_CURRENT_SOURCE_DIR} "${CMAKE_CXX_COMPILER_LAUNCHER}"
          ${GALA_INSTALL_COMPONENTS})
if(TARGET gala_shard)
  add_test(NAME install_shard_only
    COMMAND ${GALA_INSTALL_SCRIPT} shard-only ${GALA_INSTALL_WORK} ${CMAKE_CURRENT_SOURCE_DIR} "${CMAKE_CXX_COMPILER_LAUNCHER}")
endif()
set_tests_properties(install_tree PROPERTIES TIMEOUT 120 FIXTURES_SETUP gala_install LABELS install)
set_tests_properties(install_export PROPERTIES TIMEOUT 600 FIXTURES_REQUIRED gala_install LABELS install
                                                ENVIRONMENT GALA_CACHE_DIR=off)
if(TEST install_shard_only)
  set_tests_properties(install_shard_only PROPERTIES TIMEOUT 300 FIXTURES_REQUIRED gala_install LABELS install)
endif()
