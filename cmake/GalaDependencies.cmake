# Finds the Debian-packaged dependencies of the gala library targets: used by the build
# and again by galaConfig.cmake downstream (static libraries carry their private link
# dependencies). Test, benchmark, tool and trainer dependencies are found where used.
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(nlohmann_json 3 REQUIRED)
find_package(zstd REQUIRED)
find_package(TBB REQUIRED)
find_package(fmt REQUIRED)
find_package(nanoflann REQUIRED)
find_package(valijson REQUIRED)
find_package(yaml-cpp REQUIRED)  # core/yaml.h: the configuration files
find_package(PkgConfig REQUIRED)
pkg_check_modules(XXHASH REQUIRED IMPORTED_TARGET GLOBAL libxxhash)
# embodiment
find_package(urdfdom REQUIRED)
find_package(console_bridge REQUIRED)
find_package(assimp REQUIRED)
find_package(mujoco REQUIRED)
find_package(CGAL 5.5 REQUIRED)
find_package(embree 3 REQUIRED)
# human
find_package(HDF5 REQUIRED COMPONENTS CXX)
# io: PCL's io component links VTK, whose VTK::mpi needs the C language enabled
find_package(PCL 1.13 REQUIRED COMPONENTS common filters io)
