gala_add_test(embodiment_test
  SOURCES spec_test.cpp kinematics_test.cpp axes_test.cpp startup_cache_test.cpp mjcf3_test.cpp
  DEPS gala::embodiment gala::core mujoco::mujoco)
# real third-party models (MuJoCo Menagerie's 2F-85): $GALA_TEST_MODELS at run time, else
# this folder; the tests skip, naming it, where it is absent
target_compile_definitions(embodiment_test PRIVATE GALA_TEST_MODELS_DEFAULT="${PROJECT_SOURCE_DIR}/../shared/models")
# describe.h and render.h (gala-embodiment's library); OpenCV only to decode the PNGs
find_package(OpenCV 4 REQUIRED COMPONENTS core imgcodecs)
gala_add_test(embodiment_describe_test
  SOURCES describe_test.cpp
  DEPS gala::embodiment gala::core opencv_core opencv_imgcodecs)
target_include_directories(embodiment_describe_test SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
target_compile_definitions(embodiment_describe_test PRIVATE
  GALA_TEST_MODELS_DEFAULT="${PROJECT_SOURCE_DIR}/../shared/models")
gala_add_test(embodiment_arm_hand_test
  SOURCES arm_hand_test.cpp
  DEPS gala::embodiment gala::core)
