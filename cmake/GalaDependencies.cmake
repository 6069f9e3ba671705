# Finds the Debian-packaged dependencies of the gala library targets (used at build
# time and again by galaConfig.cmake downstream). Heavy optional parts find their own.
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(nlohmann_json 3 REQUIRED)
find_package(zstd REQUIRED)
find_package(TBB REQUIRED)
find_package(fmt REQUIRED)
find_package(nanoflann REQUIRED)
find_package(valijson REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(XXHASH REQUIRED IMPORTED_TARGET libxxhash)
