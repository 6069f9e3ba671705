# One library target per concern area; each module folder registers itself.
add_subdirectory(core)
add_subdirectory(geometry)
add_subdirectory(shard)
add_subdirectory(check)
