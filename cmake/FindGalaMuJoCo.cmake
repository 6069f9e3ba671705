# FindGalaMuJoCo: MuJoCo 3 for gala's MJCF loader, as the imported target mujoco::mujoco.
#
#   find_package(GalaMuJoCo [3] [REQUIRED])
#
# Where it looks (the first that is set wins; docs/building.md):
#   GALA_MUJOCO_DIR          (cache path) a MuJoCo 3 of the user's: a prefix with
#                            include/mujoco/mujoco.h and lib/ (or lib64/) libmujoco.so*, or a
#                            folder holding include/ and libmujoco.so* side by side (the
#                            mujoco wheel's package folder)
#   GALA_MUJOCO_BUILT_WITH   set by an installed galaConfig.cmake: the folder gala was built with
#   GALA_MUJOCO_VENV         (default <gala source>/.venv) the virtual environment that
#                            scripts/setup.sh makes, with the pinned mujoco wheel of
#                            python/requirements.txt: lib/python3*/site-packages/mujoco/
# Debian's libmujoco-dev (MuJoCo 2.2.2) is never picked up: it refuses MuJoCo 3 models.
#
# Defines mujoco::mujoco (shared, imported, global: include folder and library; CMake puts
# the library's folder on the build rpath) and sets GalaMuJoCo_FOUND, GalaMuJoCo_VERSION
# and the cache entries GALA_MUJOCO_ROOT, GALA_MUJOCO_INCLUDE_DIR and GALA_MUJOCO_LIBRARY
# (what was found; the top-level CMakeLists.txt writes GALA_MUJOCO_ROOT into the
# installed package config).

set(GALA_MUJOCO_DIR "" CACHE PATH "a MuJoCo 3 installation to build against (default: the mujoco wheel in .venv)")

# _gala_mujoco_probe(<folder> <include-out> <library-out>): the header folder and library
# of a MuJoCo in <folder> (prefix or wheel layout), empty when there is none
function(_gala_mujoco_probe folder inc_out lib_out)
  set(inc "")
  set(lib "")
  if(EXISTS "${folder}/include/mujoco/mujoco.h")
    set(inc "${folder}/include")
    foreach(dir "${folder}/lib" "${folder}/lib64" "${folder}")
      # libmujoco.so (a prefix's link) first, else the versioned file (the wheel has only that)
      file(GLOB candidates LIST_DIRECTORIES false "${dir}/libmujoco.so" "${dir}/libmujoco.so.*")
      if(candidates)
        list(SORT candidates)
        list(GET candidates 0 lib)
        break()
      endif()
    endforeach()
  endif()
  set(${inc_out} "${inc}" PARENT_SCOPE)
  set(${lib_out} "${lib}" PARENT_SCOPE)
endfunction()

set(_gala_mujoco_tried "")
set(_gala_mujoco_inc "")
set(_gala_mujoco_lib "")
set(_gala_mujoco_root "")
if(GALA_MUJOCO_DIR)
  set(_gala_mujoco_folders "${GALA_MUJOCO_DIR}")
  set(_gala_mujoco_from "-DGALA_MUJOCO_DIR=${GALA_MUJOCO_DIR}")
elseif(GALA_MUJOCO_BUILT_WITH)
  set(_gala_mujoco_folders "${GALA_MUJOCO_BUILT_WITH}")
  set(_gala_mujoco_from "the MuJoCo gala was built with")
else()
  if(NOT GALA_MUJOCO_VENV)
    set(GALA_MUJOCO_VENV "${PROJECT_SOURCE_DIR}/.venv")
  endif()
  file(GLOB _gala_mujoco_folders LIST_DIRECTORIES true "${GALA_MUJOCO_VENV}/lib/python3*/site-packages/mujoco")
  if(NOT _gala_mujoco_folders)
    set(_gala_mujoco_folders "${GALA_MUJOCO_VENV}/lib/python3.*/site-packages/mujoco")
  endif()
  set(_gala_mujoco_from "the project's virtual environment ${GALA_MUJOCO_VENV}")
endif()
foreach(_gala_mujoco_folder IN LISTS _gala_mujoco_folders)
  list(APPEND _gala_mujoco_tried "${_gala_mujoco_folder}")
  _gala_mujoco_probe("${_gala_mujoco_folder}" _gala_mujoco_inc _gala_mujoco_lib)
  if(_gala_mujoco_inc AND _gala_mujoco_lib)
    set(_gala_mujoco_root "${_gala_mujoco_folder}")
    break()
  endif()
endforeach()

# the version from the header: newer releases write major*1000000 + minor*1000 + patch
# (3.17.0: 3017000), older ones major*100 + minor*10 + patch (2.2.2: 222)
set(GalaMuJoCo_VERSION "")
if(_gala_mujoco_inc)
  file(STRINGS "${_gala_mujoco_inc}/mujoco/mujoco.h" _gala_mujoco_line REGEX "^#define mjVERSION_HEADER [0-9]+")
  if(_gala_mujoco_line MATCHES "mjVERSION_HEADER ([0-9]+)")
    set(_v ${CMAKE_MATCH_1})
    if(_v GREATER_EQUAL 1000000)
      math(EXPR _major "${_v} / 1000000")
      math(EXPR _minor "(${_v} / 1000) % 1000")
      math(EXPR _patch "${_v} % 1000")
    else()
      math(EXPR _major "${_v} / 100")
      math(EXPR _minor "(${_v} / 10) % 10")
      math(EXPR _patch "${_v} % 10")
    endif()
    set(GalaMuJoCo_VERSION "${_major}.${_minor}.${_patch}")
  endif()
endif()

set(_gala_mujoco_reason "")
if(NOT _gala_mujoco_lib OR NOT _gala_mujoco_inc)
  list(JOIN _gala_mujoco_tried ", " _gala_mujoco_tried_text)
  string(CONCAT _gala_mujoco_reason
      "no MuJoCo 3 in ${_gala_mujoco_from} (looked for include/mujoco/mujoco.h and libmujoco.so* in ${_gala_mujoco_tried_text}). "
      "Run scripts/setup.sh, which installs the pinned mujoco wheel of python/requirements.txt into .venv, "
      "or point -DGALA_MUJOCO_DIR=<prefix> at a MuJoCo 3 installation.")
  set(_gala_mujoco_lib "")
elseif(NOT GalaMuJoCo_VERSION OR GalaMuJoCo_VERSION VERSION_LESS 3)
  string(CONCAT _gala_mujoco_reason
      "MuJoCo ${GalaMuJoCo_VERSION} in ${_gala_mujoco_root}: gala needs MuJoCo 3 (Debian 12's libmujoco-dev is 2.2.2 and "
      "refuses MuJoCo 3 models). Run scripts/setup.sh, or point -DGALA_MUJOCO_DIR=<prefix> at a MuJoCo 3 installation.")
  set(_gala_mujoco_lib "")
endif()

set(GALA_MUJOCO_ROOT "${_gala_mujoco_root}" CACHE INTERNAL "folder of the MuJoCo found by FindGalaMuJoCo")
set(GALA_MUJOCO_INCLUDE_DIR "${_gala_mujoco_inc}" CACHE INTERNAL "MuJoCo's include folder (holds mujoco/mujoco.h)")
set(GALA_MUJOCO_LIBRARY "${_gala_mujoco_lib}" CACHE INTERNAL "MuJoCo's shared library")

include(FindPackageHandleStandardArgs)
find_package_handle_standard_args(GalaMuJoCo
  REQUIRED_VARS GALA_MUJOCO_LIBRARY GALA_MUJOCO_INCLUDE_DIR
  VERSION_VAR GalaMuJoCo_VERSION
  REASON_FAILURE_MESSAGE "${_gala_mujoco_reason}")

if(GalaMuJoCo_FOUND)
  if(NOT TARGET mujoco::mujoco)
    add_library(mujoco::mujoco SHARED IMPORTED GLOBAL)
    set_target_properties(mujoco::mujoco PROPERTIES
      IMPORTED_LOCATION "${GALA_MUJOCO_LIBRARY}"
      INTERFACE_INCLUDE_DIRECTORIES "${GALA_MUJOCO_INCLUDE_DIR}"
      GALA_MUJOCO_VERSION "${GalaMuJoCo_VERSION}")
  else()
    get_target_property(_gala_mujoco_own mujoco::mujoco GALA_MUJOCO_VERSION)
    if(NOT _gala_mujoco_own)
      message(FATAL_ERROR "mujoco::mujoco is already defined by another MuJoCo package (e.g. Debian's libmujoco-dev "
                          "through find_package(mujoco)); gala links the MuJoCo 3 of FindGalaMuJoCo "
                          "(${GALA_MUJOCO_LIBRARY}): find that one instead, or set -DGALA_MUJOCO_DIR")
    endif()
  endif()
endif()
