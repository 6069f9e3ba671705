# One library target per concern area (gala::core, gala::geometry, ...); each module
# folder registers itself with gala_add_module.
foreach(d core geometry shard check embodiment human io pairs train eval)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${d}/CMakeLists.txt AND NOT d IN_LIST GALA_SKIP_MODULES)
    add_subdirectory(${d})
  endif()
endforeach()
