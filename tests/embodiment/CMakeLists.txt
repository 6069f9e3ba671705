gala_add_test(embodiment_test
  SOURCES spec_test.cpp kinematics_test.cpp axes_test.cpp startup_cache_test.cpp
  DEPS gala::embodiment gala::core)
gala_add_test(embodiment_arm_hand_test
  SOURCES arm_hand_test.cpp
  DEPS gala::embodiment gala::core)
