# FindGalaArrow: Apache Arrow and Parquet C++ for gala's LeRobot reader, as the imported
# targets GalaArrow::arrow and GalaArrow::parquet.
#
#   find_package(GalaArrow [REQUIRED])
#
# Where it looks (the first that is set wins; docs/building.md):
#   GALA_ARROW_DIR          (cache path) an Arrow of the user's: a prefix with
#                           include/arrow/api.h, include/parquet/arrow/reader.h and lib/ (or
#                           lib64/) libarrow.so* and libparquet.so*, or a folder holding
#                           include/ and the libraries side by side (the pyarrow wheel's
#                           package folder)
#   GALA_ARROW_BUILT_WITH   set by an installed galaConfig.cmake: the folder gala was built with
#   GALA_ARROW_VENV         (default <gala source>/.venv) the virtual environment that
#                           scripts/setup.sh makes, with the pinned pyarrow wheel of
#                           python/requirements.txt: lib/python3*/site-packages/pyarrow/
# Debian 12 has no Arrow packages; the pyarrow wheel carries libarrow.so.<so>,
# libparquet.so.<so> and their headers (built with GCC's C++11 string ABI, C++17 or newer:
# a test program that passes a std::string across the boundary must link and run, or the
# package is reported as not found, with the reason).
#
# Defines GalaArrow::arrow and GalaArrow::parquet (shared, imported, global; parquet links
# arrow; CMake puts the library folder on the build rpath) and sets GalaArrow_FOUND,
# GalaArrow_VERSION and the cache entries GALA_ARROW_ROOT, GALA_ARROW_INCLUDE_DIR,
# GALA_ARROW_LIBRARY and GALA_PARQUET_LIBRARY.

set(GALA_ARROW_DIR "" CACHE PATH "an Arrow + Parquet C++ installation to build against (default: the pyarrow wheel in .venv)")

# _gala_arrow_probe(<folder> <include-out> <arrow-out> <parquet-out>)
function(_gala_arrow_probe folder inc_out arrow_out parquet_out)
  set(inc "")
  set(arrow "")
  set(parquet "")
  if(EXISTS "${folder}/include/arrow/api.h" AND EXISTS "${folder}/include/parquet/arrow/reader.h")
    set(inc "${folder}/include")
    foreach(dir "${folder}/lib" "${folder}/lib64" "${folder}")
      # the unversioned link of a prefix first, else the versioned file (the wheel has only that)
      file(GLOB a LIST_DIRECTORIES false "${dir}/libarrow.so" "${dir}/libarrow.so.*")
      file(GLOB p LIST_DIRECTORIES false "${dir}/libparquet.so" "${dir}/libparquet.so.*")
      if(a AND p)
        list(SORT a)
        list(SORT p)
        list(GET a 0 arrow)
        list(GET p 0 parquet)
        break()
      endif()
    endforeach()
  endif()
  set(${inc_out} "${inc}" PARENT_SCOPE)
  set(${arrow_out} "${arrow}" PARENT_SCOPE)
  set(${parquet_out} "${parquet}" PARENT_SCOPE)
endfunction()

set(_gala_arrow_tried "")
set(_gala_arrow_inc "")
set(_gala_arrow_lib "")
set(_gala_parquet_lib "")
set(_gala_arrow_root "")
if(GALA_ARROW_DIR)
  set(_gala_arrow_folders "${GALA_ARROW_DIR}")
  set(_gala_arrow_from "-DGALA_ARROW_DIR=${GALA_ARROW_DIR}")
elseif(GALA_ARROW_BUILT_WITH)
  set(_gala_arrow_folders "${GALA_ARROW_BUILT_WITH}")
  set(_gala_arrow_from "the Arrow gala was built with")
else()
  if(NOT GALA_ARROW_VENV)
    set(GALA_ARROW_VENV "${PROJECT_SOURCE_DIR}/.venv")
  endif()
  file(GLOB _gala_arrow_folders LIST_DIRECTORIES true "${GALA_ARROW_VENV}/lib/python3*/site-packages/pyarrow")
  if(NOT _gala_arrow_folders)
    set(_gala_arrow_folders "${GALA_ARROW_VENV}/lib/python3.*/site-packages/pyarrow")
  endif()
  set(_gala_arrow_from "the project's virtual environment ${GALA_ARROW_VENV}")
endif()
foreach(_gala_arrow_folder IN LISTS _gala_arrow_folders)
  list(APPEND _gala_arrow_tried "${_gala_arrow_folder}")
  _gala_arrow_probe("${_gala_arrow_folder}" _gala_arrow_inc _gala_arrow_lib _gala_parquet_lib)
  if(_gala_arrow_inc AND _gala_arrow_lib AND _gala_parquet_lib)
    set(_gala_arrow_root "${_gala_arrow_folder}")
    break()
  endif()
endforeach()

set(GalaArrow_VERSION "")
if(_gala_arrow_inc AND EXISTS "${_gala_arrow_inc}/arrow/util/config.h")
  file(STRINGS "${_gala_arrow_inc}/arrow/util/config.h" _gala_arrow_line REGEX "^#define ARROW_VERSION_STRING \"")
  if(_gala_arrow_line MATCHES "ARROW_VERSION_STRING \"([0-9.]+)")
    set(GalaArrow_VERSION "${CMAKE_MATCH_1}")
  endif()
endif()

set(_gala_arrow_reason "")
if(NOT _gala_arrow_inc OR NOT _gala_arrow_lib OR NOT _gala_parquet_lib)
  list(JOIN _gala_arrow_tried ", " _gala_arrow_tried_text)
  string(CONCAT _gala_arrow_reason
      "no Arrow + Parquet C++ in ${_gala_arrow_from} (looked for include/arrow/api.h, include/parquet/arrow/reader.h, "
      "libarrow.so* and libparquet.so* in ${_gala_arrow_tried_text}). Run scripts/setup.sh, which installs the pinned "
      "pyarrow wheel of python/requirements.txt into .venv, or point -DGALA_ARROW_DIR=<prefix> at an Arrow installation.")
elseif(NOT GALA_ARROW_ABI_OK_FOR STREQUAL "${_gala_arrow_lib}")
  # the ABI check: a std::string crosses into libarrow (its mangled name differs between
  # GCC's two string ABIs), and a parquet reader is made, in this project's C++ standard
  set(_gala_arrow_probe_dir "${CMAKE_BINARY_DIR}/CMakeFiles/GalaArrowProbe")
  file(WRITE "${_gala_arrow_probe_dir}/probe.cpp" [=[
#include <arrow/io/file.h>
#include <arrow/memory_pool.h>
#include <parquet/arrow/reader.h>
#include <string>
int main() {
  const std::string path = "/nonexistent/gala-arrow-probe.parquet";
  auto f = arrow::io::ReadableFile::Open(path);
  if (f.ok()) return 1;
  // the message names the file: the std::string came back intact across the boundary
  return f.status().ToString().find(path) == std::string::npos ? 2 : 0;
}
]=])
  try_run(_gala_arrow_run _gala_arrow_compiled "${_gala_arrow_probe_dir}" "${_gala_arrow_probe_dir}/probe.cpp"
    CMAKE_FLAGS "-DINCLUDE_DIRECTORIES=${_gala_arrow_inc}"
    LINK_LIBRARIES "${_gala_parquet_lib}" "${_gala_arrow_lib}" "-Wl,-rpath,${_gala_arrow_root}"
    CXX_STANDARD ${CMAKE_CXX_STANDARD} CXX_STANDARD_REQUIRED ON
    COMPILE_OUTPUT_VARIABLE _gala_arrow_compile_out RUN_OUTPUT_VARIABLE _gala_arrow_run_out)
  if(_gala_arrow_compiled AND _gala_arrow_run EQUAL 0)
    # once per library: the probe costs a few seconds of compiling
    set(GALA_ARROW_ABI_OK_FOR "${_gala_arrow_lib}" CACHE INTERNAL "library the Arrow ABI probe passed with")
  else()
    string(REGEX REPLACE "\n" " " _gala_arrow_compile_out "${_gala_arrow_compile_out}")
    string(SUBSTRING "${_gala_arrow_compile_out}" 0 600 _gala_arrow_compile_out)
    string(CONCAT _gala_arrow_reason
        "Arrow ${GalaArrow_VERSION} in ${_gala_arrow_root} does not link or run with this compiler in C++${CMAKE_CXX_STANDARD} "
        "(a std::string passed to arrow::io::ReadableFile::Open: the C++ ABI differs, _GLIBCXX_USE_CXX11_ABI?): "
        "${_gala_arrow_compile_out} ${_gala_arrow_run_out}")
  endif()
endif()
if(_gala_arrow_reason)
  set(_gala_arrow_lib "")
  set(_gala_parquet_lib "")
endif()

set(GALA_ARROW_ROOT "${_gala_arrow_root}" CACHE INTERNAL "folder of the Arrow found by FindGalaArrow")
set(GALA_ARROW_INCLUDE_DIR "${_gala_arrow_inc}" CACHE INTERNAL "Arrow's include folder (holds arrow/api.h)")
set(GALA_ARROW_LIBRARY "${_gala_arrow_lib}" CACHE INTERNAL "Arrow's shared library")
set(GALA_PARQUET_LIBRARY "${_gala_parquet_lib}" CACHE INTERNAL "Parquet's shared library")

include(FindPackageHandleStandardArgs)
find_package_handle_standard_args(GalaArrow
  REQUIRED_VARS GALA_ARROW_LIBRARY GALA_PARQUET_LIBRARY GALA_ARROW_INCLUDE_DIR
  VERSION_VAR GalaArrow_VERSION
  REASON_FAILURE_MESSAGE "${_gala_arrow_reason}")

if(GalaArrow_FOUND AND NOT TARGET GalaArrow::arrow)
  add_library(GalaArrow::arrow SHARED IMPORTED GLOBAL)
  set_target_properties(GalaArrow::arrow PROPERTIES
    IMPORTED_LOCATION "${GALA_ARROW_LIBRARY}"
    INTERFACE_INCLUDE_DIRECTORIES "${GALA_ARROW_INCLUDE_DIR}")
  add_library(GalaArrow::parquet SHARED IMPORTED GLOBAL)
  set_target_properties(GalaArrow::parquet PROPERTIES
    IMPORTED_LOCATION "${GALA_PARQUET_LIBRARY}"
    INTERFACE_INCLUDE_DIRECTORIES "${GALA_ARROW_INCLUDE_DIR}"
    INTERFACE_LINK_LIBRARIES GalaArrow::arrow)
endif()
