gala_module(geometry REQUIRES core
  PUBLIC_PACKAGES "Eigen3 3.4 NO_MODULE"
  HEADER_ONLY_PACKAGES nanoflann)
gala_add_module(geometry
  SOURCES mesh.cpp sampling.cpp transform.cpp normalize.cpp chamfer.cpp
  PUBLIC_DEPS gala::core Eigen3::Eigen
  PRIVATE_DEPS $<BUILD_INTERFACE:nanoflann::nanoflann>)
# no fused multiply-add contraction: samples, FPS choices and Chamfer values must be the
# same bytes whatever -march a build uses, and the kd-tree and brute-force Chamfer paths
# must round identically
target_compile_options(gala_geometry PRIVATE -ffp-contract=off)
