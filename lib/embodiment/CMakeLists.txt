# gala::embodiment: embodiment specs, URDF/MJCF kinematics, link-surface clouds.
# CGAL lives only in mesh_repair.cpp, Embree only in buried_cull.cpp; the PNG pictures of
# gala-embodiment (render.cpp) are drawn with gala::render; MuJoCo 3 comes from
# cmake/FindGalaMuJoCo.cmake (the pinned wheel in .venv, or -DGALA_MUJOCO_DIR).
gala_module(embodiment REQUIRES render geometry core
  PUBLIC_PACKAGES "Eigen3 3.4 NO_MODULE"
  PRIVATE_PACKAGES urdfdom console_bridge assimp "GalaMuJoCo 3" "CGAL 5.5" "embree 3")

gala_add_module(embodiment
  SOURCES spec.cpp kinematics.cpp urdf_model.cpp mjcf_model.cpp mesh_io.cpp mesh_repair.cpp cloud.cpp
          buried_cull.cpp embodiment.cpp startup_cache.cpp describe.cpp render.cpp
  PUBLIC_DEPS gala::render gala::geometry gala::core Eigen3::Eigen
  PRIVATE_DEPS urdfdom::urdfdom_model console_bridge::console_bridge assimp::assimp mujoco::mujoco
               CGAL::CGAL embree
  INTERNAL_HEADERS model_builder.h startup_cache.h)
# the library version is part of every start-up cache key
target_compile_definitions(gala_embodiment PRIVATE GALA_VERSION="${PROJECT_VERSION}")
