# gala::human: MANO model and skinning, model file, keypoint fitting, hand frames and clouds.
gala_module(human REQUIRES geometry core
  PUBLIC_PACKAGES "Eigen3 3.4 NO_MODULE"
  PRIVATE_PACKAGES "HDF5 COMPONENTS CXX")
gala_add_module(human
  SOURCES mano_model.cpp mano_pose.cpp mano_lbs.cpp mano_io.cpp mano_synthetic.cpp hand_frame.cpp
          hand_cloud.cpp mano_fit.cpp units.cpp egodex.cpp
  PUBLIC_DEPS gala::geometry gala::core Eigen3::Eigen
  PRIVATE_DEPS HDF5::HDF5
  # includes <hdf5.h>; shared with lib/io's sources, not part of the installed API
  INTERNAL_HEADERS hdf5_limits.h)
# the skinning kernels must round the same way whatever -march or function clone runs them
set_source_files_properties(mano_lbs.cpp PROPERTIES COMPILE_OPTIONS -ffp-contract=off)
