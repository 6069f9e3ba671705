# The reference latent-action trainer: the only target that links libtorch. Torch stays
# in model.cpp and trainer.cpp behind torch-free headers (config.h, ops.h, trainer.h).
if(NOT GALA_BUILD_TRAINER)
  return()
endif()
if(CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  # Debian's libtorch 1.13 headers do not compile with clang 14 in C++20 (c10::IValue)
  message(STATUS "gala: the trainer is not built with clang (libtorch 1.13 headers); use GCC for it")
  return()
endif()
find_package(Torch QUIET)
if(NOT Torch_FOUND)
  message(STATUS "gala: libtorch not found, the trainer (gala::train, gala-train, gala-encode) is not built")
  return()
endif()
gala_add_module(train
  SOURCES config.cpp model.cpp trainer.cpp encode.cpp
  PUBLIC_DEPS gala::pairs gala::shard gala::core
  PRIVATE_DEPS ${TORCH_LIBRARIES})
# torch's headers trip -Wpedantic/-Wextra in ways that are not ours
target_compile_options(gala_train PRIVATE -Wno-pedantic -Wno-extra -Wno-unused-variable)
