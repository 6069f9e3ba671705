find_package(HDF5 REQUIRED COMPONENTS CXX)
gala_add_test(human_test
  SOURCES alloc_counter.cpp mano_model_test.cpp mano_lbs_test.cpp hand_cloud_test.cpp mano_fit_test.cpp
  DEPS gala::human HDF5::HDF5)
# the pickle converter, run by Debian's python (numpy, h5py); it also loads its output
# with human_test's ManoFile.LoadsExternalFile case
add_test(NAME human_mano_pkl_to_h5
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_mano_pkl_to_h5.py
          --script ${PROJECT_SOURCE_DIR}/scripts/mano_pkl_to_h5.py --human-test $<TARGET_FILE:human_test>)
set_tests_properties(human_mano_pkl_to_h5 PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 120)
