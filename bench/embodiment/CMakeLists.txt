# Embodiment benchmarks: cloud-frames per second per core (sample-once and FPS paths).
gala_add_benchmark(embodiment_bench SOURCES embodiment_bench.cpp DEPS gala::embodiment gala::core)
target_compile_definitions(embodiment_bench PRIVATE GALA_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# Start-up: embodiment load stages in-process and whole gala-convert processes (bare,
# cache off, cold, warm).
find_package(HDF5 REQUIRED COMPONENTS CXX)
gala_add_benchmark(startup_bench SOURCES startup_bench.cpp ../io/droid_raw.cpp DEPS gala::embodiment gala::io gala::core HDF5::HDF5)
target_compile_definitions(startup_bench PRIVATE GALA_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                                 GALA_TOOLS_DIR="${CMAKE_BINARY_DIR}/bin")
# Arm-mounted hand: the xArm7 + Ability assembly (third-party test data, skipped when absent).
gala_add_benchmark(real_models_bench SOURCES real_models_bench.cpp DEPS gala::embodiment gala::core)
if(TARGET real_models_bench)
  target_compile_definitions(real_models_bench PRIVATE GALA_TEST_MODELS_DEFAULT="${CMAKE_SOURCE_DIR}/../shared/models"
    GALA_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endif()
