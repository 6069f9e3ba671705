# gala::embodiment: embodiment specs, URDF/MJCF kinematics, link-surface clouds.
# CGAL lives only in mesh_repair.cpp, Embree only in buried_cull.cpp and OpenCV (PNG
# pictures of gala-embodiment) only in render.cpp; MuJoCo 3 comes from
# cmake/FindGalaMuJoCo.cmake (the pinned wheel in .venv, or -DGALA_MUJOCO_DIR).
gala_module(embodiment REQUIRES geometry core
  PUBLIC_PACKAGES "Eigen3 3.4 NO_MODULE"
  PRIVATE_PACKAGES urdfdom console_bridge assimp "GalaMuJoCo 3" "CGAL 5.5" "embree 3"
                   "OpenCV 4 COMPONENTS core imgproc imgcodecs")

gala_add_module(embodiment
  SOURCES spec.cpp kinematics.cpp urdf_model.cpp mjcf_model.cpp mesh_io.cpp mesh_repair.cpp cloud.cpp
          buried_cull.cpp embodiment.cpp startup_cache.cpp describe.cpp render.cpp
  PUBLIC_DEPS gala::geometry gala::core Eigen3::Eigen
  PRIVATE_DEPS urdfdom::urdfdom_model console_bridge::console_bridge assimp::assimp mujoco::mujoco
               CGAL::CGAL embree opencv_core opencv_imgproc opencv_imgcodecs
  INTERNAL_HEADERS model_builder.h startup_cache.h)
target_include_directories(gala_embodiment SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
# the library version is part of every start-up cache key
target_compile_definitions(gala_embodiment PRIVATE GALA_VERSION="${PROJECT_VERSION}")
