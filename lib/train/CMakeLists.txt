# The reference latent-action trainer: the only target that links libtorch. Torch stays
# in model.cpp and trainer.cpp behind torch-free headers (config.h, ops.h, trainer.h);
# only config.h and trainer.h are installed.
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
gala_module(train REQUIRES pairs shard core PRIVATE_PACKAGES Torch)
gala_add_module(train
  SOURCES config.cpp model.cpp trainer.cpp encode.cpp
  PUBLIC_DEPS gala::pairs gala::shard gala::core
  PRIVATE_DEPS ${TORCH_LIBRARIES}
  # the public API; model_impl.h (torch) and ops.h (test entry points) stay internal
  HEADERS config.h trainer.h)
# torch's headers trip -Wpedantic/-Wextra in ways that are not ours
target_compile_options(gala_train PRIVATE -Wno-pedantic -Wno-extra -Wno-unused-variable)
