# One library target per concern area (gala::core, gala::geometry, ...); each module
# folder declares itself with gala_module and gala_add_module. A module comes after the
# modules it links; one whose module is skipped (GALA_SKIP_MODULES) is left out too.
foreach(d core geometry render shard check embodiment human io pairs preview train eval synth)
  if(d IN_LIST GALA_SKIP_MODULES)
    message(STATUS "gala: module ${d} skipped (GALA_SKIP_MODULES)")
  elseif(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${d}/CMakeLists.txt)
    add_subdirectory(${d})
  endif()
endforeach()
