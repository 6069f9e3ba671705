gala_add_test(embodiment_test
  SOURCES spec_test.cpp kinematics_test.cpp axes_test.cpp startup_cache_test.cpp mjcf3_test.cpp
  DEPS gala::embodiment gala::core mujoco::mujoco)
# real third-party models (MuJoCo Menagerie's 2F-85): $GALA_TEST_MODELS at run time, else
# this folder; the tests skip, naming it, where it is absent
target_compile_definitions(embodiment_test PRIVATE GALA_TEST_MODELS_DEFAULT="${PROJECT_SOURCE_DIR}/../shared/models")
