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
# Another libtorch than Debian's (e.g. the CUDA one of a PyPI torch wheel: GALA_TORCH_DIR =
# <site-packages>/torch; scripts/setup-cuda.sh, docs/building.md)
set(GALA_TORCH_DIR "" CACHE PATH "a libtorch prefix (or a torch wheel's torch/ folder) to build the trainer against")
if(GALA_TORCH_DIR)
  if(NOT EXISTS "${GALA_TORCH_DIR}/share/cmake/Torch/TorchConfig.cmake")
    message(FATAL_ERROR "GALA_TORCH_DIR=${GALA_TORCH_DIR} holds no share/cmake/Torch/TorchConfig.cmake")
  endif()
  set(Torch_DIR "${GALA_TORCH_DIR}/share/cmake/Torch" CACHE PATH "TorchConfig.cmake's folder" FORCE)
  # TorchConfig finds Caffe2 (the targets behind `torch`) with PATHS, searched after the
  # system's: Debian's would win
  set(Caffe2_DIR "${GALA_TORCH_DIR}/share/cmake/Caffe2" CACHE PATH "Caffe2Config.cmake's folder" FORCE)
  # a CUDA libtorch's Caffe2Config otherwise compiles and runs a probe for the GPUs of this
  # machine (and CMake 3.25 cannot compile it in C++20); gala has no CUDA sources of its
  # own, the list only silences the probe: A100, H100/H200
  if(NOT DEFINED TORCH_CUDA_ARCH_LIST AND NOT DEFINED ENV{TORCH_CUDA_ARCH_LIST})
    set(TORCH_CUDA_ARCH_LIST "8.0;9.0" CACHE STRING "CUDA architectures for torch's CMake (no gala CUDA code)")
  endif()
  # TorchConfig's find_library calls search the system folders before the prefix's lib/:
  # with Debian's libtorch installed they would mix its libc10/libtorch into this build
  foreach(_gala_torch_lib "TORCH_LIBRARY;torch" "c10_LIBRARY;c10" "C10_CUDA_LIBRARY;c10_cuda" "kineto_LIBRARY;kineto")
    list(GET _gala_torch_lib 0 _var)
    list(GET _gala_torch_lib 1 _name)
    if(EXISTS "${GALA_TORCH_DIR}/lib/lib${_name}.so")
      set(${_var} "${GALA_TORCH_DIR}/lib/lib${_name}.so" CACHE FILEPATH "from GALA_TORCH_DIR" FORCE)
    endif()
  endforeach()
endif()
find_package(Torch QUIET)
if(NOT Torch_FOUND)
  message(STATUS "gala: libtorch not found, the trainer (gala::train, gala-train, gala-encode) is not built")
  return()
endif()
gala_module(train REQUIRES pairs shard core PRIVATE_PACKAGES Torch)
gala_add_module(train
  SOURCES config.cpp model.cpp trainer.cpp encode.cpp distributed.cpp
  PUBLIC_DEPS gala::pairs gala::shard gala::core
  PRIVATE_DEPS ${TORCH_LIBRARIES}
  # the public API; model_impl.h (torch) and ops.h (test entry points) stay internal
  HEADERS config.h distributed.h trainer.h)
# a wheel's libtorch finds its CUDA runtime, cuDNN and NCCL in the nvidia-* wheels beside it
# (its own rpaths); the linker must look there too, before the system's (this machine's
# CUDA toolkit ships an older NCCL), and so must the tools at run time
if(GALA_TORCH_DIR)
  file(GLOB _gala_nvidia_libs LIST_DIRECTORIES true "${GALA_TORCH_DIR}/../nvidia/*/lib")
  if(_gala_nvidia_libs)
    list(JOIN _gala_nvidia_libs ":" _gala_nvidia_path)
    target_link_options(gala_train INTERFACE "LINKER:-rpath-link,${_gala_nvidia_path}"
                        "LINKER:-rpath,${GALA_TORCH_DIR}/lib:${_gala_nvidia_path}")
  endif()
endif()
# a wheel's libtorch ships its own fmt headers (v12), which come before Debian's on the
# include path: the trainer's sources then use fmt header-only rather than link the
# system libfmt of another version
if(GALA_TORCH_DIR AND EXISTS "${GALA_TORCH_DIR}/include/fmt/format.h")
  target_compile_definitions(gala_train PRIVATE FMT_HEADER_ONLY=1)
endif()
# data-parallel training (distributed.cpp) uses c10d's ProcessGroupGloo, whose header
# includes Gloo's (Debian: libgloo-dev; a torch wheel carries Gloo inside libtorch_cpu)
find_path(GALA_GLOO_INCLUDE_DIR gloo/context.h HINTS "${GALA_TORCH_DIR}/include")
if(NOT GALA_GLOO_INCLUDE_DIR)
  message(FATAL_ERROR "gala: Gloo's headers (gloo/context.h) are missing; install libgloo-dev (scripts/setup.sh does)")
endif()
target_include_directories(gala_train SYSTEM PRIVATE "${GALA_GLOO_INCLUDE_DIR}")
if(NOT GALA_TORCH_DIR)
  find_library(GALA_GLOO_LIBRARY gloo)
  if(GALA_GLOO_LIBRARY)
    target_link_libraries(gala_train PRIVATE "${GALA_GLOO_LIBRARY}")
  endif()
endif()
# torch's headers trip -Wpedantic/-Wextra in ways that are not ours
target_compile_options(gala_train PRIVATE -Wno-pedantic -Wno-extra -Wno-unused-variable)
